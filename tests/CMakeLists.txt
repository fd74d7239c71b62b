find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per source folder; every *_test.cc in it mirrors a source file.
function(tessera_test_folder folder)
  set(label ci)
  if(ARGC GREATER 1)
    set(label ${ARGV1})
  endif()
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  if(NOT srcs)
    return()
  endif()
  set(target tessera_${folder}_tests)
  add_executable(${target} ${srcs} ${CMAKE_CURRENT_SOURCE_DIR}/testing/test_main.cc)
  target_link_libraries(${target} PRIVATE tessera_calibrate tessera_io tessera_fixtures tessera_engine GTest::gtest)
  target_compile_definitions(${target} PRIVATE
    TESSERA_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    TESSERA_CLI="$<TARGET_FILE:tessera>")
  add_dependencies(${target} tessera)
  if(label STREQUAL "nightly")
    gtest_discover_tests(${target} PROPERTIES LABELS "${label}" TIMEOUT 3600 DISCOVERY_TIMEOUT 60)
  else()
    gtest_discover_tests(${target} PROPERTIES LABELS "${label}" DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

tessera_test_folder(engine)
tessera_test_folder(fixtures)
tessera_test_folder(io)
tessera_test_folder(calibrate)
# ceres_logging_test.cc solves a small Ceres problem of its own.
target_link_libraries(tessera_calibrate_tests PRIVATE Ceres::ceres)
tessera_test_folder(cli)
# nightly: statistical checks too long for the CI tier (minutes each).
tessera_test_folder(nightly nightly)

# nightly: the full batch calibration of specimens/ against stored golden
# results (tests/golden/calibration). Long (tens of minutes): not in the CI tier.
add_executable(tessera_golden_compare ${CMAKE_CURRENT_SOURCE_DIR}/nightly/golden_compare.cc)
target_link_libraries(tessera_golden_compare PRIVATE yaml-cpp)
add_test(NAME nightly.calibration_against_golden
         COMMAND bash -c "rm -rf nightly-calibration && $<TARGET_FILE:tessera> calibrate ${CMAKE_SOURCE_DIR}/specimens/*.yaml --out nightly-calibration --jobs 2 && $<TARGET_FILE:tessera_golden_compare> nightly-calibration ${CMAKE_SOURCE_DIR}/tests/golden/calibration"
         WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(nightly.calibration_against_golden PROPERTIES LABELS nightly TIMEOUT 14400)
