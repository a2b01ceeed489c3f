find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per ctest label; every tests/<label>/*.cpp belongs to it.
function(cardiobo_test_binary label)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*.cpp)
  if(NOT sources)
    return()
  endif()
  set(target cardiobo_${label}_tests)
  add_executable(${target} ${sources} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
  target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(${target} PRIVATE cardiobo_lib GTest::gtest_main HDF5::HDF5 ${CARDIOBO_YAML_TARGET})
  target_compile_definitions(${target} PRIVATE
    CARDIOBO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    CARDIOBO_EXECUTABLE="$<TARGET_FILE:cardiobo>")
  add_dependencies(${target} cardiobo)
  gtest_discover_tests(${target} PROPERTIES LABELS ${label} DISCOVERY_MODE PRE_TEST ${ARGN})
endfunction()

cardiobo_test_binary(unit)
cardiobo_test_binary(regression)
cardiobo_test_binary(cuda)
