# quatvk_compile_shaders(<target> <outdir> OUT_INCLUDE_DIR <files...>)
# Compiles each GLSL compute shader with glslangValidator into a C header <outdir>/shaders/<name>.spv.h
# holding `static const uint32_t quatvk_spv_<name>[]`, with a depfile so an edited #include rebuilds
# it, plus <outdir>/shaders/all.inc listing every shader (X-macro). Nothing is written to the source tree.
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

function(quatvk_compile_shaders target outdir)
  cmake_parse_arguments(ARG "OUT_INCLUDE_DIR" "" "" ${ARGN})
  set(files ${ARG_UNPARSED_ARGUMENTS})
  file(MAKE_DIRECTORY ${outdir}/shaders)
  set(headers)
  set(list_content "")
  set(include_content "")
  foreach(src IN LISTS files)
    get_filename_component(name ${src} NAME_WE)
    set(hdr ${outdir}/shaders/${name}.spv.h)
    add_custom_command(
      OUTPUT ${hdr}
      COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.1 --quiet -g0
              --vn quatvk_spv_${name} --depfile ${hdr}.d -o ${hdr} ${src}
      MAIN_DEPENDENCY ${src}
      DEPFILE ${hdr}.d
      COMMENT "glslang ${name}.comp"
      VERBATIM)
    list(APPEND headers ${hdr})
    string(APPEND list_content "QUATVK_SHADER(${name})\n")
    string(APPEND include_content "#include \"shaders/${name}.spv.h\"\n")
  endforeach()
  file(CONFIGURE OUTPUT ${outdir}/shaders/all.inc CONTENT "${list_content}")
  file(CONFIGURE OUTPUT ${outdir}/shaders/spv_includes.inc CONTENT "${include_content}")
  add_custom_target(${target} DEPENDS ${headers})
endfunction()
