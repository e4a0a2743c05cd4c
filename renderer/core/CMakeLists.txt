configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/core/version.hpp @ONLY)
add_library(cumulus_renderer STATIC request.cpp renderer.cpp output.cpp environment.cpp work.cpp)
target_include_directories(cumulus_renderer PUBLIC ${CMAKE_SOURCE_DIR}/renderer ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(cumulus_renderer PUBLIC cumulus_atmosphere cumulus_lut cumulus_clouds cumulus_image nlohmann_json::nlohmann_json
  PRIVATE cumulus_warnings)
