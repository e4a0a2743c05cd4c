# Shaders are compiled to SPIR-V at build time by glslangValidator and embedded in the binary as
# uint32_t arrays (none is committed). glslangValidator writes a depfile, so editing an included
# file (shaders/shared/*.h, shaders/lib/*.glsl) recompiles every shader that includes it.

set(CUMULUS_SHADER_SOURCES
  atmosphere/transmittance.comp
  atmosphere/multiscatter.comp
  atmosphere/irradiance.comp
  atmosphere/skyview.comp
  atmosphere/aerial.comp
  atmosphere/sky.vert
  atmosphere/sky.frag
  test/fill.comp
  test/spin.comp
  lut/lookup_test.comp
  clouds/silhouette_test.comp
  lut/particle.comp
  clouds/particles.vert
  clouds/particles.frag
  clouds/particles_volume.frag
  clouds/resolve.comp
  clouds/light.comp
  clouds/blend.comp
  clouds/cull.comp
  clouds/shafts.comp
  clouds/composite.comp
)

set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/spv)
set(headers "")
set(table "")
foreach(src IN LISTS CUMULUS_SHADER_SOURCES)
  string(MAKE_C_IDENTIFIER "${src}" ident)
  set(out ${gen_dir}/${ident}.h)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
    COMMAND ${GLSLANG_VALIDATOR} --target-env vulkan1.3 --quiet
            -I${CMAKE_CURRENT_SOURCE_DIR} --depfile ${out}.d --vn spv_${ident}
            -o ${out} ${CMAKE_CURRENT_SOURCE_DIR}/${src}
    MAIN_DEPENDENCY ${CMAKE_CURRENT_SOURCE_DIR}/${src}
    DEPFILE ${out}.d
    COMMENT "glslang ${src}"
    VERBATIM)
  list(APPEND headers ${out})
  string(APPEND includes "#include \"${ident}.h\"\n")
  string(APPEND table "    {\"${src}\", spv_${ident}, sizeof(spv_${ident}) / sizeof(uint32_t)},\n")
endforeach()

configure_file(embedded_shaders.cpp.in ${gen_dir}/embedded_shaders.cpp @ONLY)

add_library(cumulus_shaders STATIC ${gen_dir}/embedded_shaders.cpp ${headers})
target_include_directories(cumulus_shaders PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${gen_dir})
target_compile_features(cumulus_shaders PUBLIC cxx_std_20)

# Header-only view of the GLSL/C++ shared headers and pure shader math, for the CPU references.
add_library(cumulus_shader_headers INTERFACE)
target_include_directories(cumulus_shader_headers INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(cumulus_shader_headers INTERFACE GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL)
