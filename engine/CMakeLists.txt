# phui_engine: the Bullet world the vehicles live in (plants, ring contacts, sensors,
# avatars, disturbances, scenarios, ground truth, metrics).
file(GLOB PHUI_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(PHUI_ENGINE_SOURCES)
  add_library(phui_engine STATIC ${PHUI_ENGINE_SOURCES})
else()
  add_library(phui_engine INTERFACE)
endif()
if(PHUI_ENGINE_SOURCES)
  phui_target_defaults(phui_engine)
  target_link_libraries(phui_engine PUBLIC phui_vehicles phui_bullet Threads::Threads)
else()
  target_link_libraries(phui_engine INTERFACE phui_vehicles phui_bullet)
endif()
