# libFuzzer targets (configure with clang and -DQDECOMP_FUZZ=ON; docs/testing.md).
foreach(target fuzz_model_reader fuzz_solve fuzz_options fuzz_tables_reader)
  add_executable(${target} ${target}.cpp)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_model_reader PRIVATE qdecomp_core)
target_link_libraries(fuzz_solve PRIVATE qdecomp_core)
target_link_libraries(fuzz_tables_reader PRIVATE qdecomp_core)
target_link_libraries(fuzz_options PRIVATE qdecomp_cli)
