add_library(cumulus_image STATIC image.cpp exr.cpp png.cpp tonemap.cpp metrics.cpp)
target_include_directories(cumulus_image PUBLIC ${CMAKE_SOURCE_DIR}/renderer)
target_link_libraries(cumulus_image PUBLIC cumulus_common PRIVATE cumulus_shader_headers cumulus_warnings OpenEXR::OpenEXR PNG::PNG)
