cmake_minimum_required(VERSION 3.18)
project(tessera VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)

# engine: rigid segments, field elements, contact laws, ODE world. No YAML, no Ceres.
file(GLOB TESSERA_ENGINE_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/*.cc)
add_library(tessera_engine STATIC ${TESSERA_ENGINE_SRC})
target_include_directories(tessera_engine PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(tessera_engine PUBLIC Eigen3::Eigen PRIVATE PkgConfig::ODE Threads::Threads)
target_compile_definitions(tessera_engine PUBLIC dDOUBLE)

# fixtures: v-block, vises, force-controlled tester, alignment, trial runner.
file(GLOB TESSERA_FIXTURES_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/fixtures/*.cc)
add_library(tessera_fixtures STATIC ${TESSERA_FIXTURES_SRC})
target_link_libraries(tessera_fixtures PUBLIC tessera_engine)

# io: YAML specimen loader, STL/CSV readers, trial preprocessing, result writers.
file(GLOB TESSERA_IO_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/io/*.cc)
add_library(tessera_io STATIC ${TESSERA_IO_SRC})
target_link_libraries(tessera_io PUBLIC tessera_fixtures yaml-cpp)

# calibrate: Ceres fits, designs of experiments. The only library that includes Ceres.
find_package(Ceres REQUIRED)
file(GLOB TESSERA_CALIBRATE_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/calibrate/*.cc)
add_library(tessera_calibrate STATIC ${TESSERA_CALIBRATE_SRC})
target_link_libraries(tessera_calibrate PUBLIC tessera_io tessera_fixtures PRIVATE Ceres::ceres Threads::Threads)

add_executable(tessera ${CMAKE_SOURCE_DIR}/cli/main.cc)
target_link_libraries(tessera PRIVATE tessera_calibrate tessera_io tessera_fixtures)

enable_testing()
add_subdirectory(tests)
add_subdirectory(bench)
option(TESSERA_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; see docs/fuzzing.md)" OFF)
if(TESSERA_FUZZ)
  add_subdirectory(fuzz)
endif()
