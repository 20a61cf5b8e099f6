# phui_vehicles: what a vehicle is (parameters) and thinks (the paper's stack).
# Pure C++: no Bullet, no sockets, no threads. CGAL only inside the cgal splitter.
file(GLOB PHUI_VEHICLES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(phui_vehicles STATIC ${PHUI_VEHICLES_SOURCES})
phui_target_defaults(phui_vehicles)
target_link_libraries(phui_vehicles PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json PRIVATE CGAL::CGAL)
