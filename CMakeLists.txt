cmake_minimum_required(VERSION 3.22)
project(ductus VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DUCTUS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DUCTUS_NATIVE "Optimise for the building machine's CPU (SIMD in the hot kernels)" ON)
option(DUCTUS_TESTS "Build the test suite" ON)
option(DUCTUS_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only; see docs/fuzzing.md)" OFF)

# Every module links this for warnings and the shared code-generation flags.
add_library(ductus_options INTERFACE)
target_compile_options(ductus_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(DUCTUS_NATIVE)
  target_compile_options(ductus_options INTERFACE -march=native)
endif()
if(DUCTUS_SANITIZE)
  target_compile_options(ductus_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(ductus_options INTERFACE -fsanitize=address,undefined)
endif()

if(DUCTUS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang" OR NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "DUCTUS_FUZZ needs clang: configure with CC=clang CXX=clang++ (tools/fuzz build)")
  endif()
  # The libraries get coverage instrumentation and the sanitizers; the fuzz executables add the
  # libFuzzer driver (-fsanitize=fuzzer) themselves. UB aborts so that the fuzzer records it.
  target_compile_options(ductus_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  target_link_options(ductus_options INTERFACE -fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(pugixml REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBSERIALPORT REQUIRED IMPORTED_TARGET libserialport)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(LIBEVDEV REQUIRED IMPORTED_TARGET libevdev)
find_package(Threads REQUIRED)
include(GNUInstallDirs)
include(cmake/DuctusModule.cmake)

# Data shipped with the program (machine presets, examples), found next to the binary or here.
set(DUCTUS_SOURCE_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")
# Reference drawings and vectors (a copy of the project's shared data, with their licences).
set(DUCTUS_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data/reference")

add_subdirectory(planner)
add_subdirectory(motion)
add_subdirectory(firmware_link)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(tools)
add_subdirectory(firmware/arm)
# cmake --install, the CMake package and the Debian packages (docs/install.md).
include(cmake/DuctusInstall.cmake)
if(DUCTUS_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DUCTUS_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
