find_package(Catch2 2 REQUIRED)
find_package(rapidcheck REQUIRED)

# One Catch2 binary for all unit and property tests; ctest runs it in three groups: the
# default run's cases in two halves that `ctest -j2` runs side by side, balanced for the
# sanitized build of CI (unit_cli: the cases that run the built CLI, tag [cli], but the
# hostile-input catalogue; unit_core: the rest and the catalogue, tag [hostile]; together every
# case not tagged [slow], each once), and the slow cases (tag [slow]), kept out of the default
# run: `ctest -L slow` runs them.
file(GLOB_RECURSE QDECOMP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(qdecomp_tests main.cpp ${QDECOMP_TEST_SOURCES})
target_link_libraries(qdecomp_tests PRIVATE qdecomp_core qdecomp_analytic Catch2::Catch2 rapidcheck rapidcheck_catch
  nlohmann_json::nlohmann_json fmt::fmt)
target_include_directories(qdecomp_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(qdecomp_tests PRIVATE
  QDECOMP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  QDECOMP_CLI_PATH="$<TARGET_FILE:qdecomp>")
add_dependencies(qdecomp_tests qdecomp)

add_test(NAME unit_cli COMMAND qdecomp_tests "[cli]~[slow]~[hostile]" --order decl)
add_test(NAME unit_core COMMAND qdecomp_tests "~[cli]~[slow],[hostile]~[slow]" --order decl)
# RapidCheck draws its seed at random unless told: pin it so that every run is the same.
# Override with RC_PARAMS="seed=N max_success=M" when exploring.
set(QDECOMP_RC_PARAMS "seed=20030821 max_success=100" CACHE STRING "RapidCheck parameters for ctest")
set_tests_properties(unit_cli unit_core PROPERTIES LABELS "unit" ENVIRONMENT "RC_PARAMS=${QDECOMP_RC_PARAMS}")
add_test(NAME slow COMMAND qdecomp_tests "[slow]" --order decl)
set_tests_properties(slow PROPERTIES LABELS "slow" ENVIRONMENT "RC_PARAMS=${QDECOMP_RC_PARAMS}" DISABLED $<NOT:$<BOOL:${QDECOMP_SLOW_TESTS}>>)

# The build enforces the layers (docs/architecture.md): two probe objects of the solvers layer,
# built only by the ctest entry "layering" (scripts/test-layering.sh).
add_library(layering_probe_allowed OBJECT EXCLUDE_FROM_ALL layering/solvers_allowed.cpp)
target_link_libraries(layering_probe_allowed PRIVATE qdecomp_solvers)
add_library(layering_probe_violation OBJECT EXCLUDE_FROM_ALL layering/solvers_includes_worlds.cpp)
target_link_libraries(layering_probe_violation PRIVATE qdecomp_solvers)
add_test(NAME layering COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/test-layering.sh ${CMAKE_BINARY_DIR})
set_tests_properties(layering PROPERTIES LABELS "layering")
