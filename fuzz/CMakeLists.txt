# Coverage-guided fuzz targets (libFuzzer) for the input readers.
# Enabled from the top-level CMakeLists.txt with -DTESSERA_FUZZ=ON; needs
# clang (Debian 12: apt-get install -y clang libclang-rt-14-dev). Use a
# separate build directory; fuzz/run.sh does all of it. See docs/fuzzing.md.
#
# The targets compile the reader sources directly with the sanitizer flags
# (instead of linking the tessera_* libraries, which are built without them),
# so only these translation units are instrumented:
#   io/trial_csv.cc, io/specimen_yaml.cc, io/indentation_yaml.cc,
#   io/yaml_map_reader.cc, io/yaml_file.cc,
#   io/atomic_file.cc, io/results_report.cc, io/svg_plot.cc,
#   engine/field_element_parameters.cc
# yaml-cpp comes from the system (not instrumented) unless
# TESSERA_FUZZ_YAML_CPP_SOURCE_DIR names a yaml-cpp source tree, which is then
# built here with the same flags (more coverage feedback inside the parser).

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "TESSERA_FUZZ needs clang++ with libFuzzer "
                      "(cmake -DCMAKE_CXX_COMPILER=clang++ -DTESSERA_FUZZ=ON ...); "
                      "found ${CMAKE_CXX_COMPILER_ID}")
endif()

set(TESSERA_FUZZ_SANITIZERS "address,undefined" CACHE STRING
    "Sanitizers for the fuzz targets, in addition to libFuzzer")
set(TESSERA_FUZZ_YAML_CPP_SOURCE_DIR "" CACHE PATH
    "Optional yaml-cpp source tree to build instrumented (empty: system yaml-cpp)")

# -O1 -g and assertions on, whatever CMAKE_BUILD_TYPE says; UBSan findings
# abort (so libFuzzer records them as crashes) instead of only printing.
set(TESSERA_FUZZ_COMPILE_FLAGS
    -fsanitize=fuzzer-no-link,${TESSERA_FUZZ_SANITIZERS}
    -fno-sanitize-recover=all
    -fno-omit-frame-pointer
    -O1 -g -UNDEBUG)
set(TESSERA_FUZZ_LINK_FLAGS -fsanitize=fuzzer,${TESSERA_FUZZ_SANITIZERS})

if(TESSERA_FUZZ_YAML_CPP_SOURCE_DIR)
  file(GLOB TESSERA_FUZZ_YAML_CPP_SRC CONFIGURE_DEPENDS
       ${TESSERA_FUZZ_YAML_CPP_SOURCE_DIR}/src/*.cpp
       ${TESSERA_FUZZ_YAML_CPP_SOURCE_DIR}/src/contrib/*.cpp)
  if(NOT TESSERA_FUZZ_YAML_CPP_SRC)
    message(FATAL_ERROR "no yaml-cpp sources under ${TESSERA_FUZZ_YAML_CPP_SOURCE_DIR}/src")
  endif()
  add_library(tessera_fuzz_yaml_cpp STATIC ${TESSERA_FUZZ_YAML_CPP_SRC})
  target_include_directories(tessera_fuzz_yaml_cpp SYSTEM PUBLIC ${TESSERA_FUZZ_YAML_CPP_SOURCE_DIR}/include)
  target_compile_definitions(tessera_fuzz_yaml_cpp PUBLIC YAML_CPP_STATIC_DEFINE)
  target_compile_options(tessera_fuzz_yaml_cpp PRIVATE ${TESSERA_FUZZ_COMPILE_FLAGS} -w)
  set(TESSERA_FUZZ_YAML tessera_fuzz_yaml_cpp)
else()
  set(TESSERA_FUZZ_YAML yaml-cpp)
endif()

# The reader sources, instrumented.
add_library(tessera_fuzz_readers OBJECT
  ${PROJECT_SOURCE_DIR}/io/trial_csv.cc
  ${PROJECT_SOURCE_DIR}/io/specimen_yaml.cc
  ${PROJECT_SOURCE_DIR}/io/indentation_yaml.cc
  ${PROJECT_SOURCE_DIR}/io/yaml_map_reader.cc
  ${PROJECT_SOURCE_DIR}/io/yaml_file.cc
  ${PROJECT_SOURCE_DIR}/io/atomic_file.cc
  ${PROJECT_SOURCE_DIR}/engine/field_element_parameters.cc)
target_include_directories(tessera_fuzz_readers PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(tessera_fuzz_readers PUBLIC dDOUBLE)
target_compile_options(tessera_fuzz_readers PRIVATE ${TESSERA_FUZZ_COMPILE_FLAGS})
target_link_libraries(tessera_fuzz_readers PUBLIC Eigen3::Eigen ${TESSERA_FUZZ_YAML})

# The report's readers and its figures (fuzz_results_report only).
add_library(tessera_fuzz_report OBJECT
  ${PROJECT_SOURCE_DIR}/io/results_report.cc
  ${PROJECT_SOURCE_DIR}/io/svg_plot.cc)
target_include_directories(tessera_fuzz_report PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(tessera_fuzz_report PRIVATE ${TESSERA_FUZZ_COMPILE_FLAGS})
target_link_libraries(tessera_fuzz_report PUBLIC ${TESSERA_FUZZ_YAML})

foreach(t trial_csv specimen_yaml indentation_yaml results_report)
  add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cc)
  target_compile_options(fuzz_${t} PRIVATE ${TESSERA_FUZZ_COMPILE_FLAGS})
  target_link_libraries(fuzz_${t} PRIVATE tessera_fuzz_readers)
  target_link_options(fuzz_${t} PRIVATE ${TESSERA_FUZZ_LINK_FLAGS})
endforeach()
target_link_libraries(fuzz_results_report PRIVATE tessera_fuzz_report)

add_custom_target(fuzz_targets DEPENDS fuzz_trial_csv fuzz_specimen_yaml fuzz_indentation_yaml
                                       fuzz_results_report)
