add_library(cumulus_common STATIC result.cpp files.cpp blob_cache.cpp log.cpp base64.cpp memory.cpp)
target_include_directories(cumulus_common PUBLIC ${CMAKE_SOURCE_DIR}/renderer)
target_link_libraries(cumulus_common PUBLIC Threads::Threads PRIVATE cumulus_warnings ZLIB::ZLIB)
