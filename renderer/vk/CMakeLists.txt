add_library(cumulus_vk STATIC vk.cpp context.cpp resources.cpp pipeline.cpp timer.cpp)
target_include_directories(cumulus_vk PUBLIC ${CMAKE_SOURCE_DIR}/renderer)
target_link_libraries(cumulus_vk PUBLIC cumulus_common cumulus_shaders Vulkan::Vulkan PRIVATE cumulus_warnings)
