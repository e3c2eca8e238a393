find_package(Catch2 2 REQUIRED)
find_package(rapidcheck REQUIRED)

# One Catch2 binary for all unit and property tests. ctest knows each test case by its name
# (catch_discover_tests lists them after every build), so that `ctest -R NAME` runs one and a
# failure is named; each case of the hostile-input catalogue is its own ctest entry,
# "hostile/NAME". The cases tagged [slow] are entries "slow/NAME", disabled unless
# -DQDECOMP_SLOW_TESTS=ON (then `ctest -L slow` runs them).
# The cases tagged [heavy] carry the label "heavy": the costliest cases whose code paths lighter
# cases also run (the thread-count and shard equalities on large inputs, the n = 2 law's two
# computations, ...; docs/testing.md). The sanitized CI build leaves them out (`ctest -LE
# heavy`), where they cost minutes and would find nothing the light cases do not.
file(GLOB_RECURSE QDECOMP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(qdecomp_tests main.cpp ${QDECOMP_TEST_SOURCES})
target_link_libraries(qdecomp_tests PRIVATE qdecomp_core qdecomp_analytic Catch2::Catch2 rapidcheck rapidcheck_catch
  nlohmann_json::nlohmann_json fmt::fmt)
target_include_directories(qdecomp_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(qdecomp_tests PRIVATE
  QDECOMP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  QDECOMP_CLI_PATH="$<TARGET_FILE:qdecomp>")
add_dependencies(qdecomp_tests qdecomp)
# Catch2's single header, RapidCheck's and the standard headers every test file includes are
# parsed once (precompiled) instead of once per test file: docs/testing.md, "Build time".
# main.cpp defines Catch2's and RapidCheck's main, so it includes the headers itself.
target_precompile_headers(qdecomp_tests PRIVATE <catch2/catch.hpp> <rapidcheck.h>
  <rapidcheck/catch.h> <cmath> <filesystem> <fstream> <sstream> <string> <vector>
  "${PROJECT_SOURCE_DIR}/src/mdp/decomposed_mdp.hpp")
set_source_files_properties(main.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)

# RapidCheck draws its seed at random unless told: pin it so that every run is the same.
# Override with RC_PARAMS="seed=N max_success=M" when exploring.
set(QDECOMP_RC_PARAMS "seed=20030821 max_success=100" CACHE STRING "RapidCheck parameters for ctest")
option(QDECOMP_CTEST_GROUPED
  "Register the unit tests as two ctest entries (unit_cli, unit_core) instead of one per case: for the sanitized CI build, where a process per case costs minutes"
  OFF)
if(QDECOMP_CTEST_GROUPED)
  # the default run's cases in two halves that `ctest -j2` runs side by side, balanced for the
  # sanitized build (unit_cli: tag [cli] but the hostile catalogue, and the two tiny-track
  # racetrack convergence cases, 35 s of the 240 s that unit_core took beside unit_cli's 177 s
  # in the sanitized build (qdecomp_tests -d yes, docs/testing.md); unit_core: the rest and the
  # catalogue; every case not tagged [slow] once); Catch2 names a failing case in the output
  add_test(NAME unit_cli COMMAND qdecomp_tests
    "[cli]~[slow]~[hostile]~[heavy],\"racetrack convergence: tiny track*\"~[slow]~[.]~[heavy]"
    --order decl)
  add_test(NAME unit_core COMMAND qdecomp_tests
    "~[cli]~[slow]~[.]~[heavy]~\"racetrack convergence: tiny track*\",[hostile]~[slow]"
    --order decl)
  add_test(NAME heavy COMMAND qdecomp_tests "[heavy]~[slow]" --order decl)
  set_tests_properties(unit_cli unit_core PROPERTIES LABELS "unit"
    ENVIRONMENT "RC_PARAMS=${QDECOMP_RC_PARAMS}")
  set_tests_properties(heavy PROPERTIES LABELS "unit;heavy"
    ENVIRONMENT "RC_PARAMS=${QDECOMP_RC_PARAMS}")
  add_test(NAME slow COMMAND qdecomp_tests "[slow]" --order decl)
  set_tests_properties(slow PROPERTIES LABELS "slow" ENVIRONMENT "RC_PARAMS=${QDECOMP_RC_PARAMS}"
    DISABLED $<NOT:$<BOOL:${QDECOMP_SLOW_TESTS}>>)
else()
list(APPEND CMAKE_MODULE_PATH ${Catch2_DIR})
include(Catch)
# -w NoTests: an entry whose name matches no test case fails (instead of passing with nothing
# run); names hold no ',' or ';', which Catch2 and CMake lists would split. ~[.]: a spec of
# exclusions alone matches the hidden cases too (benchmarks, calibrations: run by name only).
catch_discover_tests(qdecomp_tests TEST_SPEC "~[slow]~[hostile]~[.]~[heavy]" EXTRA_ARGS
  -w NoTests PROPERTIES LABELS "unit" ENVIRONMENT "RC_PARAMS=${QDECOMP_RC_PARAMS}")
# (one label each: catch_discover_tests would split a list of labels into other properties)
catch_discover_tests(qdecomp_tests TEST_SPEC "[heavy]~[slow]~[hostile]" EXTRA_ARGS -w NoTests
  PROPERTIES LABELS "heavy" ENVIRONMENT "RC_PARAMS=${QDECOMP_RC_PARAMS}")
if(QDECOMP_SLOW_TESTS)
  set(QDECOMP_SLOW_DISABLED FALSE)
else()
  set(QDECOMP_SLOW_DISABLED TRUE)
endif()
catch_discover_tests(qdecomp_tests TEST_SPEC "[slow]" TEST_PREFIX "slow/" EXTRA_ARGS -w NoTests
  PROPERTIES LABELS "slow" DISABLED ${QDECOMP_SLOW_DISABLED}
  ENVIRONMENT "RC_PARAMS=${QDECOMP_RC_PARAMS}")
# the catalogue's other cases (a killed writer, ...) are ordinary entries
catch_discover_tests(qdecomp_tests TEST_SPEC "[hostile]~[slow]~CLI: the hostile-input catalogue"
  EXTRA_ARGS -w NoTests PROPERTIES LABELS "hostile")
# the catalogue: one entry per case, by the name in its first column (file(READ): a case's
# shell command may hold ';', which CMake lists would split)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/hostile/CASES.tsv QDECOMP_HOSTILE_TEXT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/data/hostile/CASES.tsv)
string(REGEX MATCHALL "\n[^#\t\n][^\t\n]*\t" QDECOMP_HOSTILE_NAMES "${QDECOMP_HOSTILE_TEXT}")
foreach(entry IN LISTS QDECOMP_HOSTILE_NAMES)
  string(STRIP "${entry}" name)
  add_test(NAME "hostile/${name}"
    COMMAND qdecomp_tests "CLI: the hostile-input catalogue" -c "${name}" -w NoTests)
  set_tests_properties("hostile/${name}" PROPERTIES LABELS "unit;hostile")
endforeach()
endif()

# The build enforces the layers (docs/architecture.md): two probe objects of the solvers layer,
# built only by the ctest entry "layering" (scripts/test-layering.sh).
add_library(layering_probe_allowed OBJECT EXCLUDE_FROM_ALL layering/solvers_allowed.cpp)
target_link_libraries(layering_probe_allowed PRIVATE qdecomp_solvers)
add_library(layering_probe_violation OBJECT EXCLUDE_FROM_ALL layering/solvers_includes_worlds.cpp)
target_link_libraries(layering_probe_violation PRIVATE qdecomp_solvers)
add_test(NAME layering COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/test-layering.sh ${CMAKE_BINARY_DIR})
set_tests_properties(layering PROPERTIES LABELS "layering")

# What ctest runs of the Catch2 binary: no hidden case ([.], run only by name), no entry that
# matches nothing (scripts/test-registration.py)
# (required: a check that vanished when Python is missing would pass by not running)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME registration COMMAND ${Python3_EXECUTABLE}
  ${PROJECT_SOURCE_DIR}/scripts/test-registration.py ${CMAKE_BINARY_DIR})
set_tests_properties(registration PROPERTIES LABELS "registration")
