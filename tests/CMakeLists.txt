find_package(GTest REQUIRED)
include(GoogleTest)

# Golden images live in the source tree; CUMULUS_UPDATE_GOLDENS=1 rewrites them there.
set(CUMULUS_GOLDEN_DIR ${CMAKE_CURRENT_SOURCE_DIR}/golden)
set(CUMULUS_TEST_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/out)

function(cumulus_add_test name)
  cmake_parse_arguments(T "" "FIXTURE" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main cumulus_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    CUMULUS_GOLDEN_DIR="${CUMULUS_GOLDEN_DIR}" CUMULUS_TEST_OUT_DIR="${CUMULUS_TEST_OUT_DIR}")
  if(T_FIXTURE)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${T_LABELS}" TIMEOUT 900
      FIXTURES_REQUIRED ${T_FIXTURE})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${T_LABELS}" TIMEOUT 900)
  endif()
endfunction()

cumulus_add_test(cumulus_common_test SOURCES common_test.cpp LIBS cumulus_common LABELS unit)
cumulus_add_test(cumulus_image_test SOURCES image_test.cpp LIBS cumulus_image LABELS unit)
cumulus_add_test(cumulus_request_test SOURCES request_test.cpp LIBS cumulus_renderer LABELS unit)
# OpenEXR's own Imf::CubeMap / Imf::LatLongMap are the reference for the environment layouts.
cumulus_add_test(cumulus_environment_test SOURCES environment_test.cpp LIBS cumulus_renderer OpenEXR::OpenEXR LABELS unit)
cumulus_add_test(cumulus_atmosphere_math_test SOURCES atmosphere_math_test.cpp LIBS cumulus_atmosphere LABELS unit)
cumulus_add_test(cumulus_vk_test SOURCES vk_test.cpp gpu_fixture.cpp LIBS cumulus_vk LABELS gpu)
cumulus_add_test(cumulus_atmosphere_gpu_test SOURCES atmosphere_gpu_test.cpp gpu_fixture.cpp LIBS cumulus_atmosphere LABELS gpu)
# The golden tests share the reference-particle tables (~40 s to compute) through a cache in the
# build tree; one setup step fills it, instead of every golden process computing them at once.
add_test(NAME cumulus_fill_test_lut_cache
  COMMAND cumulus precompute --quiet --cache-dir ${CUMULUS_TEST_OUT_DIR}/lut-cache)
set_tests_properties(cumulus_fill_test_lut_cache PROPERTIES FIXTURES_SETUP test_lut_cache LABELS golden TIMEOUT 900)
cumulus_add_test(cumulus_golden_test SOURCES golden_test.cpp gpu_fixture.cpp LIBS cumulus_renderer LABELS golden
  FIXTURE test_lut_cache)
cumulus_add_test(cumulus_cli_test SOURCES cli_test.cpp LIBS cumulus_image cumulus_common LABELS cli)
target_compile_definitions(cumulus_cli_test PRIVATE CUMULUS_CLI_PATH="$<TARGET_FILE:cumulus>")
add_dependencies(cumulus_cli_test cumulus)
cumulus_add_test(cumulus_lut_test SOURCES lut_test.cpp LIBS cumulus_lut LABELS unit)
cumulus_add_test(cumulus_lut_gpu_test SOURCES lut_gpu_test.cpp gpu_fixture.cpp LIBS cumulus_lut LABELS gpu)
cumulus_add_test(cumulus_clouds_test SOURCES clouds_test.cpp LIBS cumulus_clouds cumulus_image LABELS unit)
cumulus_add_test(cumulus_reference_test SOURCES reference_test.cpp LIBS cumulus_clouds LABELS unit)
cumulus_add_test(cumulus_volume_blend_test SOURCES volume_blend_test.cpp LIBS cumulus_clouds LABELS unit)
cumulus_add_test(cumulus_clouds_gpu_test SOURCES clouds_gpu_test.cpp gpu_fixture.cpp LIBS cumulus_renderer LABELS gpu)

# A measurement, not a test: production vs finer scattering discretisation (minutes).
add_executable(cumulus_lut_convergence tools/lut_convergence.cpp)
target_link_libraries(cumulus_lut_convergence PRIVATE cumulus_lut cumulus_warnings)

# The HTTP service: a real server on an ephemeral loopback port, real clients; the SIGTERM test
# runs the cumulus-server binary, the match test the CLI. Cloud renders use the shared LUT cache.
cumulus_add_test(cumulus_server_test SOURCES server_test.cpp gpu_fixture.cpp LIBS cumulus_service LABELS server
  FIXTURE test_lut_cache)
target_compile_definitions(cumulus_server_test PRIVATE CUMULUS_CLI_PATH="$<TARGET_FILE:cumulus>"
  CUMULUS_SERVER_PATH="$<TARGET_FILE:cumulus-server>")
add_dependencies(cumulus_server_test cumulus cumulus-server)
# A measurement, not a test: latency and throughput of a running server under N clients.
add_executable(cumulus_serve_bench tools/serve_bench.cpp)
target_link_libraries(cumulus_serve_bench PRIVATE cumulus_common PkgConfig::HTTPLIB cumulus_warnings)

# Render tests against a running server, normally the container image (.ci/container sets
# CUMULUS_CONTAINER_URL; without it they skip). CUMULUS_UPDATE_GOLDENS=1 renders the goldens on
# the host, from the shared LUT cache.
cumulus_add_test(cumulus_container_test SOURCES container_test.cpp LIBS cumulus_renderer PkgConfig::HTTPLIB
  LABELS container FIXTURE test_lut_cache)

# The jobs API of the HTTP service: progress, cancellation, restart, idempotency, the queue
# limit, sequences as tar archives, fairness with /v1/render. Each test has its own results
# directory under build/tests/out/jobs; renders use the shared LUT cache.
cumulus_add_test(cumulus_jobs_test SOURCES jobs_test.cpp gpu_fixture.cpp LIBS cumulus_service cumulus_image LABELS server
  FIXTURE test_lut_cache)
