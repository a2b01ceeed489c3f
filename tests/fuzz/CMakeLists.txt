# The fuzz targets (tests/fuzz/<target>.cpp, one LLVMFuzzerTestOneInput each; tools/fuzz.sh runs them).
# With CARDIOBO_FUZZ (clang) each links libFuzzer as fuzz_<target>; in the normal build each links
# replay_main.cpp instead and the ctest fuzz_replay.<target> runs it over tests/data/fuzz/<target>/,
# the seeds and every input that once crashed a reader.
set(CARDIOBO_FUZZ_TARGETS hdf5_files yaml_config infarct_spec opencarp_mesh surface_files electrode_csv ecg_table)

foreach(target IN LISTS CARDIOBO_FUZZ_TARGETS)
  if(CARDIOBO_FUZZ)
    set(binary fuzz_${target})
    add_executable(${binary} ${CMAKE_CURRENT_SOURCE_DIR}/${target}.cpp)
    target_compile_options(${binary} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${binary} PRIVATE -fsanitize=fuzzer,address,undefined)
  else()
    set(binary fuzz_replay_${target})
    add_executable(${binary} ${CMAKE_CURRENT_SOURCE_DIR}/${target}.cpp ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
    add_test(NAME fuzz_replay.${target} COMMAND ${binary} ${CMAKE_SOURCE_DIR}/tests/data/fuzz/${target})
    set_tests_properties(fuzz_replay.${target} PROPERTIES LABELS unit TIMEOUT 60)
    # Under tools/sanitize.sh, the damaged HDF5 files get malloc's NULL for libhdf5's 2^40-byte
    # requests, as glibc gives it, and no leak check of libhdf5's own leaks (tools/fuzz.sh says why).
    if(target STREQUAL "hdf5_files")
      set_tests_properties(fuzz_replay.${target} PROPERTIES
        ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::allocator_may_return_null=1:detect_leaks=0")
    endif()
  endif()
  target_compile_options(${binary} PRIVATE -Wall -Wextra -Wpedantic)
  target_link_libraries(${binary} PRIVATE cardiobo_lib)
endforeach()
