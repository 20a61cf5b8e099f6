cmake_minimum_required(VERSION 3.25)
project(phui VERSION 0.1.0 LANGUAGES CXX)

# phui: physical human-UAV interaction sandbox (Rajappa, Buelthoff, Stegagno, IJRR 2017).
# One build for everything: libraries per top-level folder, one CLI binary `phui`.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PHUI_BUILD_TESTS "Build unit/integration tests" ON)
option(PHUI_BUILD_BENCHMARKS "Build Google Benchmark binaries" ON)
option(PHUI_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
# libFuzzer targets tests/fuzz/fuzz_*.cpp (clang only; instruments all code for coverage
# with -fsanitize=fuzzer-no-link). Combine with PHUI_SANITIZE=ON; `--target fuzz` builds
# just the fuzzers and the libraries they link (scripts/test: build-fuzz, docs/ci.md).
option(PHUI_FUZZ "Build the libFuzzer targets (clang; use with PHUI_SANITIZE)" OFF)

# Instruction set of our own code. Bullet, CGAL and the other libraries are Debian's, built
# for baseline x86-64; what this sets is how our code (the stack, sensors, world) is
# compiled. "auto": x86-64-v3 (AVX2, FMA, BMI2: x86-64 server CPUs since about 2015) when
# the machine that builds runs it, else baseline x86-64; or any -march value ("x86-64" for
# a binary that runs on every x86-64 CPU, "native"). Results are deterministic for a build
# (any thread count); builds for different instruction sets differ in the last bits
# (Eigen's vectorised sums run in another order), so reference hashes are per instruction
# set (docs/performance.md). Floating-point contraction is off for every build: no result
# depends on where a compiler chose to fuse a multiply and an add.
set(PHUI_ARCH auto CACHE STRING "-march for our code: auto (x86-64-v3 when this machine runs it), or a -march value")
add_compile_options(-ffp-contract=off)
set(PHUI_ARCH_USED "the compiler's default for ${CMAKE_SYSTEM_PROCESSOR}")  # not x86-64
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  if(PHUI_ARCH STREQUAL "auto")
    set(_check ${CMAKE_BINARY_DIR}/phui_cpu_check.cpp)
    file(WRITE ${_check} "int main() {\n  __builtin_cpu_init();\n"
      "  return __builtin_cpu_supports(\"avx2\") && __builtin_cpu_supports(\"fma\") && "
      "__builtin_cpu_supports(\"bmi2\") ? 0 : 1;\n}\n")
    try_run(PHUI_CPU_HAS_V3 PHUI_CPU_CHECK_COMPILED ${CMAKE_BINARY_DIR} ${_check})
    if(PHUI_CPU_CHECK_COMPILED AND PHUI_CPU_HAS_V3 EQUAL 0)
      set(PHUI_ARCH_USED x86-64-v3)
    else()
      set(PHUI_ARCH_USED x86-64)
      message(WARNING "phui: this CPU does not run x86-64-v3 (AVX2, FMA, BMI2): building for baseline "
        "x86-64 (slower; results differ in the last bits from x86-64-v3 builds)")
    endif()
  else()
    set(PHUI_ARCH_USED ${PHUI_ARCH})
  endif()
  add_compile_options(-march=${PHUI_ARCH_USED})
  message(STATUS "phui: our code built for -march=${PHUI_ARCH_USED} (PHUI_ARCH=${PHUI_ARCH})")
endif()
add_compile_definitions(PHUI_BUILD_ARCH="${PHUI_ARCH_USED}")

# Warnings for our own code only (third-party headers are included as SYSTEM).
set(PHUI_WARNINGS -Wall -Wextra -Wpedantic -Wshadow=local -Wno-missing-field-initializers)
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  list(REMOVE_ITEM PHUI_WARNINGS -Wshadow=local)  # GCC-only spelling (clang: unknown option)
endif()
if(PHUI_SANITIZE)
  # PHUI_SANITIZE=1 lets long randomised tests run a subset of their cases (tests/case_stride.hpp)
  add_compile_definitions(PHUI_SANITIZE=1)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(PHUI_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PHUI_FUZZ needs clang (libFuzzer): add -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# ---- third-party (Debian packages, installed by scripts/install-deps) ----
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
# Bullet, double precision build (Debian ships BulletConfig-float64.cmake).
find_file(PHUI_BULLET_F64_CONFIG BulletConfig-float64.cmake
  PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/bullet /usr/lib/cmake/bullet REQUIRED)
include(${PHUI_BULLET_F64_CONFIG})
add_library(phui_bullet INTERFACE)
target_include_directories(phui_bullet SYSTEM INTERFACE ${BULLET_ROOT_DIR}/${BULLET_INCLUDE_DIR})
target_compile_definitions(phui_bullet INTERFACE BT_USE_DOUBLE_PRECISION)
target_link_libraries(phui_bullet INTERFACE BulletDynamics-float64 BulletCollision-float64 LinearMath-float64)
find_package(CGAL REQUIRED)
find_package(Threads REQUIRED)

function(phui_target_defaults tgt)
  target_compile_options(${tgt} PRIVATE ${PHUI_WARNINGS})
  target_include_directories(${tgt} PUBLIC ${PROJECT_SOURCE_DIR})
endfunction()

add_subdirectory(vehicles)
add_subdirectory(engine)
add_subdirectory(server)
add_subdirectory(tools/phui)

if(PHUI_BUILD_TESTS OR PHUI_BUILD_BENCHMARKS OR PHUI_FUZZ)
  enable_testing()
  add_subdirectory(tests)
endif()
