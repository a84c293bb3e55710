# frontel_lcm_types(TARGET <name> PACKAGE <pkg> DIRECTORY <dir> TYPES <t>...)
#
# Generates C++ headers for the listed .lcm files at build time into the build
# tree (an INTERFACE library <name> carries the include path) and, when a JDK
# and lcm.jar are present, a jar <name>.jar of the Java classes for lcm-spy.
#
# The C++ headers come in two layers: lcm-gen writes its own into
# lcmgen/<name>/raw, and lcm_check_gen (lcmtypes/wire, built first) writes
# lcmgen/<name>/cpp/<pkg>/<type>.hpp, which includes lcm-gen's and adds the
# type's bounded pre-decode check (frontel::wire::WireCheck<type>, used by the
# bus guard), plus <pkg>/wire_types.hpp listing every type, and
# <pkg>/<type>_fields.hpp, the type's reflection (frontel::wire::Fields: its
# members for a visitor and the JSON Schema of its JSON form; frontel-foxglove
# shows any channel with it), with <pkg>/fields_all.hpp including them all. So every listed
# type has its check, with no hand work for a new one.
# Every <dir>/*.lcm must be listed: an unlisted file fails the configure (and,
# through CONFIGURE_DEPENDS, the next build), so a type cannot silently go
# missing from the jar or the headers.
function(frontel_lcm_types)
  cmake_parse_arguments(ARG "" "TARGET;PACKAGE;DIRECTORY" "TYPES" ${ARGN})
  set(gen_dir "${CMAKE_BINARY_DIR}/lcmgen/${ARG_TARGET}")

  file(GLOB present CONFIGURE_DEPENDS RELATIVE "${ARG_DIRECTORY}" "${ARG_DIRECTORY}/*.lcm")
  foreach(f IN LISTS present)
    string(REGEX REPLACE "\\.lcm$" "" t "${f}")
    if(NOT t IN_LIST ARG_TYPES)
      message(FATAL_ERROR "${ARG_DIRECTORY}/${f} is not listed in ${ARG_TARGET}'s TYPES: add it to the list")
    endif()
  endforeach()

  set(lcm_files "")
  set(raw_files "")
  set(hpp_files "")
  set(java_files "")
  foreach(t IN LISTS ARG_TYPES)
    if(NOT EXISTS "${ARG_DIRECTORY}/${t}.lcm")
      message(FATAL_ERROR "${ARG_TARGET} lists ${t} but ${ARG_DIRECTORY}/${t}.lcm does not exist")
    endif()
    list(APPEND lcm_files "${ARG_DIRECTORY}/${t}.lcm")
    list(APPEND raw_files "${gen_dir}/raw/${ARG_PACKAGE}/${t}.hpp")
    list(APPEND hpp_files "${gen_dir}/cpp/${ARG_PACKAGE}/${t}.hpp" "${gen_dir}/cpp/${ARG_PACKAGE}/${t}_fields.hpp")
    list(APPEND java_files "${gen_dir}/java/${ARG_PACKAGE}/${t}.java")
  endforeach()

  add_custom_command(
    OUTPUT ${raw_files}
    COMMAND ${CMAKE_COMMAND} -E make_directory "${gen_dir}/raw"
    COMMAND ${LCM_GEN_EXECUTABLE} --cpp --cpp-std=c++11 --cpp-hpath "${gen_dir}/raw" ${lcm_files}
    DEPENDS ${lcm_files}
    COMMENT "lcm-gen --cpp ${ARG_PACKAGE} (${ARG_TARGET})"
    VERBATIM)
  # The raw headers include their nested types as "<pkg>/<type>.hpp", which
  # the include path resolves to the checked headers in cpp/ (raw/ is not on it).
  add_custom_command(
    OUTPUT ${hpp_files} "${gen_dir}/cpp/${ARG_PACKAGE}/wire_types.hpp" "${gen_dir}/cpp/${ARG_PACKAGE}/fields_all.hpp"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${gen_dir}/cpp/${ARG_PACKAGE}"
    COMMAND frontel_lcm_check_gen --package ${ARG_PACKAGE} --out "${gen_dir}/cpp" --raw-include "../../raw/"
            ${lcm_files}
    DEPENDS ${lcm_files} frontel_lcm_check_gen
    COMMENT "lcm_check_gen ${ARG_PACKAGE} (${ARG_TARGET})"
    VERBATIM)
  add_custom_target(${ARG_TARGET}_cpp DEPENDS ${raw_files} ${hpp_files} "${gen_dir}/cpp/${ARG_PACKAGE}/wire_types.hpp")
  add_library(${ARG_TARGET} INTERFACE)
  add_dependencies(${ARG_TARGET} ${ARG_TARGET}_cpp)
  # SYSTEM: generated code is not ours to keep -Wextra clean.
  target_include_directories(${ARG_TARGET} SYSTEM INTERFACE "${gen_dir}/cpp")
  target_link_libraries(${ARG_TARGET} INTERFACE frontel_wire LCM::lcm)

  if(Java_JAVAC_EXECUTABLE AND Java_JAR_EXECUTABLE AND LCM_JAR)
    set(jar "${CMAKE_BINARY_DIR}/java/${ARG_TARGET}.jar")
    add_custom_command(
      OUTPUT "${jar}"
      COMMAND ${CMAKE_COMMAND} -E rm -rf "${gen_dir}/java" "${gen_dir}/classes"
      COMMAND ${CMAKE_COMMAND} -E make_directory "${gen_dir}/java" "${gen_dir}/classes" "${CMAKE_BINARY_DIR}/java"
      COMMAND ${LCM_GEN_EXECUTABLE} --java --jpath "${gen_dir}/java" ${lcm_files}
      COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn --release 8 -cp "${LCM_JAR}" -d "${gen_dir}/classes" ${java_files}
      COMMAND ${Java_JAR_EXECUTABLE} cf "${jar}" -C "${gen_dir}/classes" .
      DEPENDS ${lcm_files}
      COMMENT "lcm-gen --java ${ARG_PACKAGE} -> ${ARG_TARGET}.jar"
      VERBATIM)
    add_custom_target(${ARG_TARGET}_jar ALL DEPENDS "${jar}")
    set_property(GLOBAL APPEND PROPERTY FRONTEL_LCM_JARS "${jar}")
  endif()
endfunction()
