# phui_server: websocket server (protocol, sessions, telemetry, commands) and the
# front of the real-hardware link.
file(GLOB PHUI_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
if(PHUI_SERVER_SOURCES)
  add_library(phui_server STATIC ${PHUI_SERVER_SOURCES})
  phui_target_defaults(phui_server)
  target_link_libraries(phui_server PUBLIC phui_engine phui_vehicles Threads::Threads)
else()
  add_library(phui_server INTERFACE)
  target_link_libraries(phui_server INTERFACE phui_engine)
endif()
