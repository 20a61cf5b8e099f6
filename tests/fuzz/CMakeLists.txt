# libFuzzer targets: one executable per tests/fuzz/fuzz_*.cpp, into <build>/fuzz/.
# Configured only with -DPHUI_FUZZ=ON (clang; the top-level CMakeLists adds
# -fsanitize=fuzzer-no-link to all code). Run them with scripts/fuzz (docs/ci.md).
# Each target may name extra seed folders (shipped configs, ...) in a comment line
#   // fuzz-seeds: configs/vehicles
# and libFuzzer flags in
#   // fuzz-flags: -max_len=65536
# besides its own seed corpus tests/fuzz/corpus/<target>/.
file(GLOB fuzz_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${fuzz_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  phui_target_defaults(${name})
  target_link_libraries(${name} PRIVATE phui_server phui_engine phui_vehicles)
  target_compile_definitions(${name} PRIVATE PHUI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  list(APPEND phui_fuzz_targets ${name})
endforeach()
# `cmake --build <dir> --target fuzz` builds every fuzzer
add_custom_target(fuzz DEPENDS ${phui_fuzz_targets})
