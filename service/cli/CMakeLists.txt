add_executable(cumulus main.cpp commands.cpp)
target_link_libraries(cumulus PRIVATE cumulus_renderer cumulus_warnings)
