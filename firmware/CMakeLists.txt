# inclino firmware core: a C99 library (static for firmware, shared for host bindings)
# and its unit tests (ctest). Shared test vectors live in ../testdata (written by Python).
cmake_minimum_required(VERSION 3.13)
project(inclino_firmware VERSION 0.1 LANGUAGES C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(INCLINO_BUILD_TESTS "Build the ctest unit tests" ON)
set(INCLINO_TESTDATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../testdata" CACHE PATH
    "Folder of the shared test vectors")

set(INCLINO_SOURCES src/tilt.c src/calib.c src/frame.c src/pipeline.c)
set(INCLINO_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wdouble-promotion -Wconversion
    -Werror)

# -DINCLINO_SANITIZE=ON: every target under AddressSanitizer and UndefinedBehaviorSanitizer,
# any finding fatal (make test builds the core and runs ctest so, in a second build folder).
# -DINCLINO_FUZZ=ON (clang only, implies the sanitizers): the libFuzzer targets of the two
# decoders, fuzz_frame_decode and fuzz_cal_blob (fuzz/).
option(INCLINO_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(INCLINO_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(INCLINO_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "INCLINO_FUZZ needs clang (libFuzzer); configure with CC=clang")
  endif()
  set(INCLINO_SANITIZE ON)
endif()
if(INCLINO_SANITIZE)
  set(INCLINO_SAN_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all
      -fno-omit-frame-pointer -g)
  if(INCLINO_FUZZ)
    list(APPEND INCLINO_SAN_FLAGS -fsanitize=fuzzer-no-link)
  endif()
  add_compile_options(${INCLINO_SAN_FLAGS})
  add_link_options(-fsanitize=address,undefined)
endif()

find_library(MATH_LIBRARY m)

add_library(inclino STATIC ${INCLINO_SOURCES})
target_include_directories(inclino PUBLIC include)
target_compile_options(inclino PRIVATE ${INCLINO_WARNINGS})
# float32 only: no fast-math (the shared vectors need IEEE rounding), no contraction into
# fused multiply-adds so host and target round the same way.
target_compile_options(inclino PRIVATE -ffp-contract=off)
if(MATH_LIBRARY)
  target_link_libraries(inclino PUBLIC ${MATH_LIBRARY})
endif()

# The shared library the Python side loads through ctypes (inclino.firmware.chain).
add_library(inclino_shared SHARED ${INCLINO_SOURCES})
set_target_properties(inclino_shared PROPERTIES OUTPUT_NAME inclino C_VISIBILITY_PRESET default)
target_include_directories(inclino_shared PUBLIC include)
target_compile_options(inclino_shared PRIVATE ${INCLINO_WARNINGS} -ffp-contract=off)
if(MATH_LIBRARY)
  target_link_libraries(inclino_shared PUBLIC ${MATH_LIBRARY})
endif()

if(INCLINO_BUILD_TESTS)
  enable_testing()
  foreach(t test_core test_vectors)
    add_executable(${t} tests/${t}.c)
    target_link_libraries(${t} PRIVATE inclino)
    target_include_directories(${t} PRIVATE ${INCLINO_TESTDATA_DIR})
    target_compile_options(${t} PRIVATE -Wall -Wextra -Werror -ffp-contract=off)
    target_compile_definitions(${t} PRIVATE INCLINO_TESTDATA_DIR="${INCLINO_TESTDATA_DIR}")
    add_test(NAME ${t} COMMAND ${t})
  endforeach()
endif()

if(INCLINO_FUZZ)
  foreach(f fuzz_frame_decode fuzz_cal_blob)
    add_executable(${f} fuzz/${f}.c)
    target_link_libraries(${f} PRIVATE inclino)
    target_compile_options(${f} PRIVATE -Wall -Wextra -Werror -fsanitize=fuzzer)
    target_link_options(${f} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
