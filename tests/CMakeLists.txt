# Tests: one GoogleTest executable per area (tests/<area>/*.cpp), benchmarks in tests/bench.
find_package(GTest REQUIRED)
include(GoogleTest)

function(phui_add_test_area area)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(test_${area} ${srcs})
  phui_target_defaults(test_${area})
  target_link_libraries(test_${area} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_${area} PRIVATE PHUI_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             PHUI_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set_target_properties(test_${area} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  gtest_discover_tests(test_${area} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${area})
  # ctest label `slow` for gtest cases whose suite or test name starts with SLOW_ (e.g.
  # TEST(PaperScenario, SLOW_Sec8Force)): scripts/test runs them in the main build but
  # skips them under the sanitizers (ctest -LE slow). See tests/README.md. Runs at ctest
  # time, after the discovered list (test_<area>_TESTS) is known.
  set(label_file ${CMAKE_CURRENT_BINARY_DIR}/test_${area}_label_slow.cmake)
  file(WRITE ${label_file}
       "foreach(t IN LISTS test_${area}_TESTS)\n"
       "  if(t MATCHES \"(^|[./])SLOW_\")\n"
       "    set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${area};slow\")\n"
       "  endif()\n"
       "endforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${label_file})
endfunction()

if(PHUI_BUILD_TESTS)
  phui_add_test_area(vehicles phui_vehicles CGAL::CGAL)
  phui_add_test_area(engine phui_engine phui_vehicles)
  phui_add_test_area(server phui_server phui_engine phui_vehicles)
  phui_add_test_area(cli phui_vehicles)
  # the cache hints survive the optimiser (tests/vehicles/probe/prefetch_probe.cpp)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
    add_library(prefetch_probe OBJECT vehicles/probe/prefetch_probe.cpp)
    phui_target_defaults(prefetch_probe)
    add_test(NAME prefetch_hints_emitted
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vehicles/probe/check_prefetch_emitted.sh
                     $<TARGET_OBJECTS:prefetch_probe>)
    set_tests_properties(prefetch_hints_emitted PROPERTIES LABELS vehicles)
  endif()
endif()

# libFuzzer targets (tests/fuzz/fuzz_*.cpp), with -DPHUI_FUZZ=ON (clang): see docs/ci.md
if(PHUI_FUZZ)
  add_subdirectory(fuzz)
endif()

if(PHUI_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_*.cpp)
  foreach(src ${bench_srcs})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    phui_target_defaults(${name})
    target_link_libraries(${name} PRIVATE phui_server phui_engine phui_vehicles CGAL::CGAL benchmark::benchmark)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  endforeach()
endif()
