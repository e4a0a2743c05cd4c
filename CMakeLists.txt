cmake_minimum_required(VERSION 3.25)
project(cumulus VERSION 0.1.0 LANGUAGES C CXX)

# Layers, each a CMake target that links only downwards:
#   cumulus_common  (errors, hashing, files, on-disk blob cache; no Vulkan)
#   cumulus_vk      (instance, device, handles, memory, pipelines, submission, timestamps)
#   cumulus_image   (float images, EXR/PNG, tone mapping, comparison metrics)
#   cumulus_atmosphere (atmosphere LUTs, sky, aerial perspective)     uses vk
#   cumulus_renderer   (request schema + Renderer facade)             uses all above
#   cumulus (CLI)                                                      uses renderer

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(CUMULUS_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(CUMULUS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CUMULUS_BUILD_TESTS "Build the test suite" ON)

# Warnings for our own targets only (third-party headers are included as SYSTEM).
add_library(cumulus_warnings INTERFACE)
target_compile_options(cumulus_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  -Wnon-virtual-dtor -Wcast-align -Woverloaded-virtual
  # (-Wnull-dereference is left out: GCC 12 reports false positives inside libstdc++.)
  # Vulkan structs are initialised as {sType} with the rest zeroed by the language; that idiom
  # is what -Wmissing-field-initializers flags.
  -Wno-missing-field-initializers
  $<$<BOOL:${CUMULUS_WERROR}>:-Werror>)
if(CUMULUS_SANITIZE)
  # GCC 12 under the sanitizers reports false maybe-uninitialized / stringop-overflow warnings
  # inside libstdc++ (std::regex, vector::resize); they stay warnings there.
  target_compile_options(cumulus_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined -Wno-error=maybe-uninitialized -Wno-error=stringop-overflow)
  target_link_options(cumulus_warnings INTERFACE -fsanitize=address,undefined)
endif()

find_package(Vulkan REQUIRED)
find_package(OpenEXR REQUIRED CONFIG)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json REQUIRED CONFIG)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

add_subdirectory(shaders)
add_subdirectory(renderer)
add_subdirectory(service)

if(CUMULUS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
