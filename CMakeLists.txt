cmake_minimum_required(VERSION 3.22)
project(cardiobo VERSION 0.1.0 LANGUAGES C CXX)  # C: FindHDF5 probes with a C compile

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

set(CARDIOBO_CUDA AUTO CACHE STRING "Build the CUDA backend: AUTO (when nvcc is found), ON or OFF")
set_property(CACHE CARDIOBO_CUDA PROPERTY STRINGS AUTO ON OFF)
set(CARDIOBO_MPI AUTO CACHE STRING "Build with MPI: AUTO (when found), ON or OFF")
set_property(CACHE CARDIOBO_MPI PROPERTY STRINGS AUTO ON OFF)
option(CARDIOBO_TESTS "Build the tests" ON)
option(CARDIOBO_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; see tools/fuzz.sh)" OFF)
# The CPU kernels are written for wide SIMD; x86-64-v3 (AVX2 + FMA) runs on every x86 server of the
# last decade. Set to "" for a baseline build or "native" for this machine only.
set(CARDIOBO_CPU_ARCH "x86-64-v3" CACHE STRING "-march= for the CPU code (empty: compiler default)")

# ---- dependencies: imported targets only, nothing downloaded --------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(nanoflann REQUIRED)
find_package(NLopt REQUIRED)  # libnlopt-cxx-dev: L-BFGS-B for the GP fit and the acquisition (nlopt.hpp wraps the C API)
find_package(OpenMP REQUIRED COMPONENTS CXX)
if(TARGET yaml-cpp::yaml-cpp)
  set(CARDIOBO_YAML_TARGET yaml-cpp::yaml-cpp)
else()
  set(CARDIOBO_YAML_TARGET yaml-cpp)   # yaml-cpp < 0.8 exports an un-namespaced target
endif()

set(CARDIOBO_HAVE_MPI OFF)
if(NOT CARDIOBO_MPI STREQUAL "OFF")
  if(CARDIOBO_MPI STREQUAL "ON")
    find_package(MPI REQUIRED COMPONENTS CXX)
  else()
    find_package(MPI COMPONENTS CXX QUIET)
  endif()
  if(MPI_CXX_FOUND)
    set(CARDIOBO_HAVE_MPI ON)
  endif()
endif()

set(CARDIOBO_HAVE_CUDA OFF)
if(NOT CARDIOBO_CUDA STREQUAL "OFF")
  include(CheckLanguage)
  if(NOT CMAKE_CUDA_COMPILER AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
  endif()
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      # A100 (8.0) and H100/H200 (9.0, which the resident plans need); override with -DCMAKE_CUDA_ARCHITECTURES=...
      set(CMAKE_CUDA_ARCHITECTURES "80;90")
    endif()
    enable_language(CUDA)
    set(CMAKE_CUDA_STANDARD 17)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    find_package(CUDAToolkit REQUIRED)
    set(CARDIOBO_HAVE_CUDA ON)
  elseif(CARDIOBO_CUDA STREQUAL "ON")
    message(FATAL_ERROR "CARDIOBO_CUDA=ON but no CUDA compiler was found")
  endif()
endif()
message(STATUS "cardiobo: CUDA backend ${CARDIOBO_HAVE_CUDA}, MPI ${CARDIOBO_HAVE_MPI}")

# ---- build-time facts and the embedded default config ----------------------------------------
file(READ ${CMAKE_SOURCE_DIR}/configs/hearts/patient1.yaml CARDIOBO_DEFAULT_HEART_YAML)
file(READ ${CMAKE_SOURCE_DIR}/configs/simulation.yaml CARDIOBO_DEFAULT_SIMULATION_YAML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/configs/hearts/patient1.yaml ${CMAKE_SOURCE_DIR}/configs/simulation.yaml)
if(CARDIOBO_HAVE_CUDA)
  set(CARDIOBO_HAVE_CUDA_BOOL true)
else()
  set(CARDIOBO_HAVE_CUDA_BOOL false)
endif()
if(CARDIOBO_HAVE_MPI)
  set(CARDIOBO_HAVE_MPI_BOOL true)
else()
  set(CARDIOBO_HAVE_MPI_BOOL false)
endif()
configure_file(cmake/build_info.cpp.in ${CMAKE_BINARY_DIR}/generated/build_info.cpp @ONLY)
set(CARDIOBO_COMMIT_SOURCE ${CMAKE_BINARY_DIR}/generated/build_commit.cpp)
add_custom_target(cardiobo_commit_stamp
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUTPUT=${CARDIOBO_COMMIT_SOURCE}
          -P ${CMAKE_SOURCE_DIR}/cmake/commit_stamp.cmake
  BYPRODUCTS ${CARDIOBO_COMMIT_SOURCE}
  COMMENT "Stamping the source commit")

# ---- the library ------------------------------------------------------------------------------
file(GLOB_RECURSE CARDIOBO_CORE_SOURCES CONFIGURE_DEPENDS src/core/*.cpp)
file(GLOB CARDIOBO_IO_AND_CPU_SOURCES CONFIGURE_DEPENDS src/io/*.cpp src/cpu/*.cpp)
list(APPEND CARDIOBO_CORE_SOURCES ${CARDIOBO_IO_AND_CPU_SOURCES})
add_library(cardiobo_lib ${CARDIOBO_CORE_SOURCES} ${CMAKE_BINARY_DIR}/generated/build_info.cpp ${CARDIOBO_COMMIT_SOURCE})
add_dependencies(cardiobo_lib cardiobo_commit_stamp)
set_target_properties(cardiobo_lib PROPERTIES OUTPUT_NAME cardiobo POSITION_INDEPENDENT_CODE ON EXPORT_NAME cardiobo)
add_library(cardiobo::cardiobo ALIAS cardiobo_lib)
target_include_directories(cardiobo_lib PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
                                        PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_compile_options(cardiobo_lib PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic>)
# A field's simulation must not depend on the other fields of its run (an estimate over R MPI ranks
# equals the serial one bit for bit): the one-field, narrow and blocked loops of the CPU simulator
# sum in one order, and without contraction each product and sum is rounded the same way whether the
# compiler vectorised the loop or not (it fused some of them into FMAs and not others).
set_source_files_properties(src/cpu/ensemble_cpu.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
if(CARDIOBO_CPU_ARCH AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag("-march=${CARDIOBO_CPU_ARCH}" CARDIOBO_HAVE_MARCH)
  if(CARDIOBO_HAVE_MARCH)
    # PUBLIC: Eigen's alignment and vector types depend on it, so every translation unit that
    # shares Eigen objects with the library must be compiled the same way.
    # The host code of the .cu files too: an Eigen matrix allocated there with 16-byte alignment
    # and freed in a 32-byte (AVX) translation unit crashes (seen in the CUDA VAE's encode).
    target_compile_options(cardiobo_lib PUBLIC $<$<COMPILE_LANGUAGE:CXX>:-march=${CARDIOBO_CPU_ARCH}>
                                               $<$<COMPILE_LANGUAGE:CUDA>:-Xcompiler=-march=${CARDIOBO_CPU_ARCH}>)
  endif()
endif()
if(CARDIOBO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CARDIOBO_FUZZ=ON needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # fuzzer-no-link: the library's edges feed the fuzzer's coverage; only the targets link libFuzzer.
  target_compile_options(cardiobo_lib PUBLIC -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  target_link_options(cardiobo_lib PUBLIC -fsanitize=address,undefined)
endif()
target_link_libraries(cardiobo_lib
  PUBLIC Eigen3::Eigen spdlog::spdlog fmt::fmt
  PRIVATE HDF5::HDF5 ${CARDIOBO_YAML_TARGET} nanoflann::nanoflann NLopt::nlopt OpenMP::OpenMP_CXX)
if(CARDIOBO_HAVE_MPI)
  target_link_libraries(cardiobo_lib PUBLIC MPI::MPI_CXX)
  target_compile_definitions(cardiobo_lib PUBLIC CARDIOBO_HAVE_MPI=1)
endif()
# The backend seam (include/cardiobo/backend/seam.hpp): the CUDA entry points come from the kernels
# when CUDA is built, else from one stub unit that throws the "built without CUDA" DeviceError.
if(CARDIOBO_HAVE_CUDA)
  file(GLOB CARDIOBO_CUDA_SOURCES CONFIGURE_DEPENDS src/cuda/*.cu)
  target_sources(cardiobo_lib PRIVATE ${CARDIOBO_CUDA_SOURCES})
  target_link_libraries(cardiobo_lib PRIVATE CUDA::cudart CUDA::cublas)
  set_target_properties(cardiobo_lib PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
  # Eigen's constexpr helpers are host functions; the .cu files only pass Eigen types through.
  target_compile_options(cardiobo_lib PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr>)
else()
  target_sources(cardiobo_lib PRIVATE src/cuda/not_built.cpp)
endif()

# ---- the executable ---------------------------------------------------------------------------
file(GLOB CARDIOBO_APP_SOURCES CONFIGURE_DEPENDS src/app/*.cpp)
add_executable(cardiobo ${CARDIOBO_APP_SOURCES})
target_include_directories(cardiobo PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_compile_options(cardiobo PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(cardiobo PRIVATE cardiobo_lib CLI11::CLI11 ${CARDIOBO_YAML_TARGET} OpenMP::OpenMP_CXX)

if(CARDIOBO_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CARDIOBO_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# ---- install: the program, its configs, tools, jobs and docs; the library with a package config
# so that a C++ project can find_package(cardiobo) and link cardiobo::cardiobo (examples/).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(CARDIOBO_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/cardiobo)
set(CARDIOBO_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/cardiobo)
install(TARGETS cardiobo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS cardiobo_lib EXPORT cardioboTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/cardiobo DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT cardioboTargets NAMESPACE cardiobo:: DESTINATION ${CARDIOBO_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/cardioboConfig.cmake.in ${CMAKE_BINARY_DIR}/cardioboConfig.cmake
                              INSTALL_DESTINATION ${CARDIOBO_INSTALL_CMAKEDIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/cardioboConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/cardioboConfig.cmake ${CMAKE_BINARY_DIR}/cardioboConfigVersion.cmake
        DESTINATION ${CARDIOBO_INSTALL_CMAKEDIR})
install(DIRECTORY configs/ DESTINATION ${CARDIOBO_INSTALL_DATADIR}/configs)
install(DIRECTORY jobs/ DESTINATION ${CARDIOBO_INSTALL_DATADIR}/jobs USE_SOURCE_PERMISSIONS)
install(DIRECTORY tools/ DESTINATION ${CARDIOBO_INSTALL_DATADIR}/tools USE_SOURCE_PERMISSIONS
        PATTERN "__pycache__" EXCLUDE)
install(DIRECTORY examples/ DESTINATION ${CARDIOBO_INSTALL_DATADIR}/examples)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES README.md LICENSE CITATION.cff DESTINATION ${CMAKE_INSTALL_DOCDIR})
