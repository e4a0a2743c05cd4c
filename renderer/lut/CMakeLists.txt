add_library(cumulus_lut STATIC noise.cpp particle.cpp optical_depth.cpp scattering.cpp cloud_luts.cpp cloud_lut_gpu.cpp)
target_include_directories(cumulus_lut PUBLIC ${CMAKE_SOURCE_DIR}/renderer)
target_link_libraries(cumulus_lut PUBLIC cumulus_vk cumulus_image cumulus_shader_headers PRIVATE cumulus_warnings)
