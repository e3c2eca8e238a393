# A tiny project that uses an installed qdecomp (docs/cpp.md):
#   cmake --install build --prefix PREFIX
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=PREFIX
#   cmake --build build-consumer && build-consumer/consumer examples/illusion.qdm
cmake_minimum_required(VERSION 3.20)
project(qdecomp_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(qdecomp REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE qdecomp::core)
