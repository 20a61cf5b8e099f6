# The `phui` CLI: one binary, one file per subcommand (cmd_<name>.cpp).
file(GLOB PHUI_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(phui ${PHUI_CLI_SOURCES})
phui_target_defaults(phui)
target_link_libraries(phui PRIVATE phui_server phui_engine phui_vehicles)
set_target_properties(phui PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
