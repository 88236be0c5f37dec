# quatvk_compile_shaders(<target> <outdir> [OUT_INCLUDE_DIR] <files...>
#                        [VARIANT <name> <file> <DEFINE=VALUE[,DEFINE=VALUE...]>]...)
# Compiles each GLSL compute shader with glslangValidator into a C header <outdir>/shaders/<name>.spv.h
# holding `static const uint32_t quatvk_spv_<name>[]` (one vk::ShaderId <name> each), with a depfile
# so an edited #include rebuilds it, plus <outdir>/shaders/all.inc listing every shader (X-macro).
# A plain <file> is one shader named after the file. VARIANT compiles <file> (.comp or .glsl) once
# more as shader <name> with the given preprocessor defines (comma-separated): one source, several
# kernels (e.g. QVK_FAST=1 / QVK_FAST=0, see shaders/io.glsl) without wrapper files.
# Nothing is written to the source tree.
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

function(quatvk_compile_shaders target outdir)
  set(entries)  # name|file|defines
  set(args ${ARGN})
  list(LENGTH args count)
  set(i 0)
  while(i LESS count)
    list(GET args ${i} tok)
    if(tok STREQUAL "OUT_INCLUDE_DIR")
      math(EXPR i "${i} + 1")
    elseif(tok STREQUAL "VARIANT")
      math(EXPR last "${i} + 3")
      if(NOT last LESS count)
        message(FATAL_ERROR "quatvk_compile_shaders: VARIANT needs <name> <file> <defines>")
      endif()
      math(EXPR a "${i} + 1")
      math(EXPR b "${i} + 2")
      list(GET args ${a} vname)
      list(GET args ${b} vfile)
      list(GET args ${last} vdefs)
      list(APPEND entries "${vname}|${vfile}|${vdefs}")
      math(EXPR i "${i} + 4")
    else()
      get_filename_component(name ${tok} NAME_WE)
      list(APPEND entries "${name}|${tok}|")
      math(EXPR i "${i} + 1")
    endif()
  endwhile()

  file(MAKE_DIRECTORY ${outdir}/shaders)
  set(headers)
  set(list_content "")
  set(include_content "")
  foreach(entry IN LISTS entries)
    string(REPLACE "|" ";" parts "${entry}")
    list(GET parts 0 name)
    list(GET parts 1 src)
    list(LENGTH parts np)
    set(defs "")
    if(np GREATER 2)
      list(GET parts 2 defs)
    endif()
    set(dflags)
    if(defs)
      string(REPLACE "," ";" deflist "${defs}")
      foreach(d IN LISTS deflist)
        list(APPEND dflags "-D${d}")
      endforeach()
    endif()
    set(hdr ${outdir}/shaders/${name}.spv.h)
    get_filename_component(srcname ${src} NAME)
    add_custom_command(
      OUTPUT ${hdr}
      COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.1 --quiet -g0 -S comp ${dflags}
              --vn quatvk_spv_${name} --depfile ${hdr}.d -o ${hdr} ${src}
      MAIN_DEPENDENCY ${src}
      DEPFILE ${hdr}.d
      COMMENT "glslang ${name} (${srcname} ${defs})"
      VERBATIM)
    list(APPEND headers ${hdr})
    string(APPEND list_content "QUATVK_SHADER(${name})\n")
    string(APPEND include_content "#include \"shaders/${name}.spv.h\"\n")
  endforeach()
  file(CONFIGURE OUTPUT ${outdir}/shaders/all.inc CONTENT "${list_content}")
  file(CONFIGURE OUTPUT ${outdir}/shaders/spv_includes.inc CONTENT "${include_content}")
  add_custom_target(${target} DEPENDS ${headers})
endfunction()
