# The HTTP render service: a library (tested in-process) and the cumulus-server binary.
find_package(PkgConfig REQUIRED)
# Debian builds cpp-httplib as a shared library; its .pc carries the defines the library was
# compiled with (OpenSSL, zlib, brotli), which every includer must repeat.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)  # GLOBAL: tests/tools use it too

add_library(cumulus_service STATIC config.cpp metrics.cpp worker.cpp jobs.cpp tar.cpp openapi.cpp server.cpp)
target_include_directories(cumulus_service PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(cumulus_service PUBLIC cumulus_renderer cumulus_image cumulus_common PkgConfig::HTTPLIB
  PRIVATE cumulus_warnings)

add_executable(cumulus-server main.cpp)
target_link_libraries(cumulus-server PRIVATE cumulus_service cumulus_warnings)
