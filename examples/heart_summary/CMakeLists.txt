# A program of one's own on the cardiobo library: after `cmake --install build --prefix PREFIX`,
#   cmake -S examples/heart_summary -B build-example -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-example
cmake_minimum_required(VERSION 3.22)
project(heart_summary LANGUAGES C CXX)  # C: the HDF5 package probes with a C compile
find_package(cardiobo 0.1 REQUIRED)
add_executable(heart_summary heart_summary.cpp)
target_link_libraries(heart_summary PRIVATE cardiobo::cardiobo)
