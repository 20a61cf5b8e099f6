# phui_server: websocket server (protocol, sessions, telemetry, commands) and the
# front of the real-hardware link.
file(GLOB PHUI_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)

# ---- websocketpp 0.8.2 (Debian) on Boost.Asio 1.74 ----
# 0.8.2 does not parse as C++20: it spells constructors/destructors of class templates
# with template-ids (`~basic<concurrency,names>()`), which C++20 (DR 2237) forbids. Fixed
# upstream after 0.8.2. Rather than building the server as C++17 we overlay patched copies
# of the four affected headers (same content, template-ids dropped) ahead of /usr/include.
find_path(PHUI_WEBSOCKETPP_INCLUDE_DIR websocketpp/version.hpp REQUIRED)
find_path(PHUI_BOOST_ASIO_INCLUDE_DIR boost/asio.hpp REQUIRED)
set(PHUI_WSPP_OVERLAY ${CMAKE_CURRENT_BINARY_DIR}/websocketpp-cxx20)
foreach(f endpoint.hpp roles/server_endpoint.hpp logger/basic.hpp logger/syslog.hpp)
  file(READ ${PHUI_WEBSOCKETPP_INCLUDE_DIR}/websocketpp/${f} txt)
  string(REGEX REPLACE "~(endpoint|server|basic|syslog)<[^>\n]*>\\(\\)" "~\\1()" txt "${txt}")
  string(REGEX REPLACE "\n([ ]+)(server|basic|syslog)<[a-z_,]+>\\(" "\n\\1\\2(" txt "${txt}")
  file(WRITE ${PHUI_WSPP_OVERLAY}.tmp/${f} "${txt}")
  # copy only when changed, so re-running cmake does not rebuild the server
  configure_file(${PHUI_WSPP_OVERLAY}.tmp/${f} ${PHUI_WSPP_OVERLAY}/websocketpp/${f} COPYONLY)
endforeach()
add_library(phui_websocketpp INTERFACE)
target_include_directories(phui_websocketpp SYSTEM BEFORE INTERFACE ${PHUI_WSPP_OVERLAY})
# std:: (not boost::) for websocketpp's memory/functional/thread/system_error vocabulary
target_compile_definitions(phui_websocketpp INTERFACE _WEBSOCKETPP_CPP11_STL_)
target_link_libraries(phui_websocketpp INTERFACE Threads::Threads)

# ---- JSON Schemas of the protocol (server/schema/*.json), embedded for Foxglove ----
file(GLOB PHUI_SCHEMAS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/schema/*.json)
set(PHUI_SCHEMA_BUNDLE ${CMAKE_CURRENT_BINARY_DIR}/schema_bundle.cpp)
add_custom_command(
  OUTPUT ${PHUI_SCHEMA_BUNDLE}
  COMMAND ${CMAKE_COMMAND} -DOUT=${PHUI_SCHEMA_BUNDLE} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/schema
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_schemas.cmake
  DEPENDS ${PHUI_SCHEMAS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_schemas.cmake
  COMMENT "Embedding protocol JSON Schemas")

add_library(phui_server STATIC ${PHUI_SERVER_SOURCES} ${PHUI_SCHEMA_BUNDLE})
phui_target_defaults(phui_server)
target_link_libraries(phui_server PUBLIC phui_engine phui_vehicles phui_websocketpp Threads::Threads)
