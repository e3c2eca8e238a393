cmake_minimum_required(VERSION 3.20)
project(qdecomp VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

option(QDECOMP_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(QDECOMP_BUILD_TESTS "Build the tests" ON)
option(QDECOMP_BUILD_PROOFS "Build the symbolic proofs (needs GiNaC)" ON)
option(QDECOMP_BUILD_BENCH "Build the benchmarks" ON)
option(QDECOMP_SLOW_TESTS "Enable the ctest entry for tests tagged [slow] (ctest -L slow)" OFF)
option(QDECOMP_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; docs/testing.md)" OFF)
option(QDECOMP_BUILD_PYTHON "Build the Python module (needs pybind11-dev, python3-dev, python3-numpy)" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12 reports false -Wrestrict positives inside std::string concatenation (GCC PR 105329).
  add_compile_options(-Wno-restrict)
endif()
if(QDECOMP_FUZZ)
  # every object instrumented for coverage-guided fuzzing, address and undefined behaviour
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(QDECOMP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(GMP REQUIRED)            # cmake/FindGMP.cmake: GMP::gmp, GMP::gmpxx
find_package(FLINT REQUIRED)          # cmake/FindFLINT.cmake: FLINT::flint
find_package(SuiteSparse REQUIRED)    # cmake/FindSuiteSparse.cmake: SuiteSparse::umfpack
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)        # CRC-32 of the .npz members written (src/oracle/npy_write.cpp)
find_package(NLopt REQUIRED)       # the fishery arbitrator (src/learn/fishery_arbitrator.cpp)

# ---- the library, one target per layer (docs/architecture.md) ----
# Each layer's headers are reachable only through its own include root,
# build/layers/<layer>/qdecomp/<layer> (a symbolic link to the source folder), which a target
# sees only by linking that layer. So `#include "qdecomp/worlds/racetrack.hpp"` in a solver
# fails to compile: the build enforces the layering (a layer includes itself and what it
# links, directly or through another layer; -> = links):
#   mdp                                    the model, exact scalars, file formats
#   random -> mdp                          random streams
#   solvers -> mdp                         certified references
#   worlds -> random                       the paper's worlds as models and samplers
#   approx -> random                       function approximators
#   learn -> worlds, approx                learners, simulators, multi-seed runs
#   oracle -> learn, solvers               judging other people's learners
#   analytic                               closed forms over a generic scalar (headers)
#   experiments -> learn, solvers, analytic   the paper's experiments and reports
#   cli, python -> everything
# qdecomp_core (qdecomp::core) links them all, for programs that use the whole library.
function(qdecomp_layer_root name dir)
  set(root ${CMAKE_CURRENT_BINARY_DIR}/layers/${name})
  file(MAKE_DIRECTORY ${root}/qdecomp)
  if(NOT EXISTS ${root}/qdecomp/${name})
    file(CREATE_LINK ${dir} ${root}/qdecomp/${name} SYMBOLIC)
  endif()
  set(QDECOMP_LAYER_ROOT ${root} PARENT_SCOPE)
endfunction()
# The headers of a layer, as a header set seen through its root (installed as
# include/qdecomp/<layer>/*.hpp). With QDECOMP_VERIFY_HEADERS (on when the tests are built) the
# build also compiles each header alone with only its layer's usage requirements (CMake's
# VERIFY_INTERFACE_HEADER_SETS): a header that includes a layer above its own, or that is not
# self-contained, fails the build.
option(QDECOMP_VERIFY_HEADERS "Compile every public header alone with its layer's includes"
  ${QDECOMP_BUILD_TESTS})
set(CMAKE_VERIFY_INTERFACE_HEADER_SETS ${QDECOMP_VERIFY_HEADERS})
if(QDECOMP_VERIFY_HEADERS)
  # CMake leaves its verification targets out of `all`: built with everything, here
  add_custom_target(qdecomp_verify_headers ALL)
  add_dependencies(qdecomp_verify_headers all_verify_interface_header_sets)
endif()
function(qdecomp_header_set target scope name dir)
  file(GLOB headers CONFIGURE_DEPENDS ${dir}/*.hpp)
  list(TRANSFORM headers REPLACE "^${dir}/" "${QDECOMP_LAYER_ROOT}/qdecomp/${name}/")
  target_sources(${target} ${scope} FILE_SET HEADERS BASE_DIRS ${QDECOMP_LAYER_ROOT}
    FILES ${headers})
endfunction()
set(QDECOMP_LAYERS)
function(qdecomp_layer name dir)
  qdecomp_layer_root(${name} ${dir})
  file(GLOB sources CONFIGURE_DEPENDS ${dir}/*.cpp)
  add_library(qdecomp_${name} STATIC ${sources})
  add_library(qdecomp::${name} ALIAS qdecomp_${name})
  set_target_properties(qdecomp_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(qdecomp_${name} PUBLIC
    $<BUILD_INTERFACE:${QDECOMP_LAYER_ROOT}> $<INSTALL_INTERFACE:include>)
  qdecomp_header_set(qdecomp_${name} PUBLIC ${name} ${dir})
  set(QDECOMP_LAYERS ${QDECOMP_LAYERS} qdecomp_${name} PARENT_SCOPE)
endfunction()
qdecomp_layer(mdp ${CMAKE_CURRENT_SOURCE_DIR}/src/mdp)
target_link_libraries(qdecomp_mdp PUBLIC Eigen3::Eigen GMP::gmpxx GMP::gmp)
qdecomp_layer(random ${CMAKE_CURRENT_SOURCE_DIR}/src/random)
target_link_libraries(qdecomp_random PUBLIC qdecomp_mdp)
qdecomp_layer(solvers ${CMAKE_CURRENT_SOURCE_DIR}/solvers)
target_link_libraries(qdecomp_solvers PUBLIC qdecomp_mdp nlohmann_json::nlohmann_json
  PRIVATE FLINT::flint SuiteSparse::umfpack Threads::Threads)
qdecomp_layer(worlds ${CMAKE_CURRENT_SOURCE_DIR}/src/worlds)
target_link_libraries(qdecomp_worlds PUBLIC qdecomp_random PRIVATE Threads::Threads)
qdecomp_layer(approx ${CMAKE_CURRENT_SOURCE_DIR}/src/approx)
target_link_libraries(qdecomp_approx PUBLIC qdecomp_random)
qdecomp_layer(learn ${CMAKE_CURRENT_SOURCE_DIR}/src/learn)
target_link_libraries(qdecomp_learn PUBLIC qdecomp_worlds qdecomp_approx Threads::Threads
  PRIVATE NLopt::nlopt)
qdecomp_layer(oracle ${CMAKE_CURRENT_SOURCE_DIR}/src/oracle)
target_link_libraries(qdecomp_oracle PUBLIC qdecomp_learn qdecomp_solvers fmt::fmt
  PRIVATE ZLIB::ZLIB)

# analytic closed forms: header-only, over a generic scalar
qdecomp_layer_root(analytic ${CMAKE_CURRENT_SOURCE_DIR}/analytic)
add_library(qdecomp_analytic INTERFACE)
add_library(qdecomp::analytic ALIAS qdecomp_analytic)
set_target_properties(qdecomp_analytic PROPERTIES EXPORT_NAME analytic)
target_include_directories(qdecomp_analytic INTERFACE
  $<BUILD_INTERFACE:${QDECOMP_LAYER_ROOT}> $<INSTALL_INTERFACE:include>)
qdecomp_header_set(qdecomp_analytic INTERFACE analytic ${CMAKE_CURRENT_SOURCE_DIR}/analytic)

qdecomp_layer(experiments ${CMAKE_CURRENT_SOURCE_DIR}/src/experiments)
target_link_libraries(qdecomp_experiments PUBLIC qdecomp_learn qdecomp_solvers qdecomp_analytic
  nlohmann_json::nlohmann_json PRIVATE fmt::fmt Threads::Threads)

add_library(qdecomp_core INTERFACE)
add_library(qdecomp::core ALIAS qdecomp_core)
set_target_properties(qdecomp_core PROPERTIES EXPORT_NAME core)
target_link_libraries(qdecomp_core INTERFACE ${QDECOMP_LAYERS} qdecomp_analytic)

# ---- CLI ----
# the commands as a library (also parsed by tests/fuzz/fuzz_options.cpp), main() apart
file(GLOB QDECOMP_CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
list(REMOVE_ITEM QDECOMP_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/cli/main.cpp)
qdecomp_layer_root(cli ${CMAKE_CURRENT_SOURCE_DIR}/src/cli)
add_library(qdecomp_cli STATIC ${QDECOMP_CLI_SOURCES})
target_include_directories(qdecomp_cli PUBLIC ${QDECOMP_LAYER_ROOT})
target_link_libraries(qdecomp_cli PUBLIC qdecomp_core CLI11::CLI11
  nlohmann_json::nlohmann_json fmt::fmt)
add_executable(qdecomp src/cli/main.cpp)
target_link_libraries(qdecomp PRIVATE qdecomp_cli)

enable_testing()
# ---- Python module (python/, docs/python.md): Debian's /usr/bin/python3, which has numpy ----
if(QDECOMP_BUILD_PYTHON)
  if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG)
  if(pybind11_FOUND AND Python_FOUND)
    set_property(TARGET ${QDECOMP_LAYERS} PROPERTY POSITION_INDEPENDENT_CODE ON)
    add_subdirectory(python)
  else()
    message(WARNING "qdecomp: Python module not built (pybind11-dev or python3-dev missing; "
      "scripts/install-deps.sh installs them)")
  endif()
endif()
if(QDECOMP_BUILD_TESTS)
  add_subdirectory(tests)
  # find_package(qdecomp) from an install prefix, by a tiny project (examples/consumer); not in
  # instrumented builds, whose static library an uninstrumented consumer cannot link
  if(NOT QDECOMP_SANITIZE AND NOT QDECOMP_FUZZ)
    add_test(NAME consumer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test-consumer.sh
      ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(consumer PROPERTIES LABELS "consumer")
  endif()
endif()
if(QDECOMP_BUILD_PROOFS)
  add_subdirectory(proofs)
endif()
if(QDECOMP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(QDECOMP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# ---- install / export so that other projects can find_package(qdecomp) ----
include(GNUInstallDirs)
# public headers: include/qdecomp/<layer>/*.hpp, the header sets (the CLI's are not public)
install(TARGETS ${QDECOMP_LAYERS} qdecomp_core qdecomp_analytic EXPORT qdecompTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  FILE_SET HEADERS DESTINATION include)
install(TARGETS qdecomp RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT qdecompTargets NAMESPACE qdecomp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/qdecomp)
install(FILES cmake/qdecompConfig.cmake cmake/FindGMP.cmake cmake/FindFLINT.cmake
  cmake/FindSuiteSparse.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/qdecomp)
