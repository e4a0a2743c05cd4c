add_library(cumulus_clouds STATIC field.cpp cloud_pass.cpp tiles.cpp shadow.cpp reference.cpp)
target_include_directories(cumulus_clouds PUBLIC ${CMAKE_SOURCE_DIR}/renderer)
target_link_libraries(cumulus_clouds PUBLIC cumulus_lut cumulus_atmosphere cumulus_image PRIVATE cumulus_warnings)
