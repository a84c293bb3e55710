# lcm-spy finds every type of our jar (needs a JDK and liblcm-java).
if(NOT (Java_JAVAC_EXECUTABLE AND LCM_JAR))
  message(WARNING "no JDK or lcm.jar: the lcm-spy type check is not built")
  return()
endif()
set(classes "${CMAKE_CURRENT_BINARY_DIR}/classes")
add_custom_command(
  OUTPUT "${classes}/SpyTypesCheck.class"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${classes}"
  COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn --release 8 -cp "${LCM_JAR}" -d "${classes}"
          "${CMAKE_CURRENT_SOURCE_DIR}/SpyTypesCheck.java"
  DEPENDS SpyTypesCheck.java
  VERBATIM)
add_custom_target(spy_types_check ALL DEPENDS "${classes}/SpyTypesCheck.class" frontel_lcmtypes_jar procman_lcmtypes_jar)
set(jar "${CMAKE_BINARY_DIR}/java/frontel_lcmtypes.jar")
add_test(NAME lcm_spy_type_discovery
         COMMAND ${Java_JAVA_EXECUTABLE} -cp "${LCM_JAR}:${jar}:${classes}" SpyTypesCheck "${jar}"
                 "${PROJECT_SOURCE_DIR}/lcmtypes")
set_tests_properties(lcm_spy_type_discovery PROPERTIES LABELS unit TIMEOUT 60)
set(procman_jar "${CMAKE_BINARY_DIR}/java/procman_lcmtypes.jar")
add_test(NAME lcm_spy_type_discovery_procman
         COMMAND ${Java_JAVA_EXECUTABLE} -cp "${LCM_JAR}:${procman_jar}:${classes}" SpyTypesCheck "${procman_jar}"
                 "${PROJECT_SOURCE_DIR}/lcmtypes/procman_lcm")
set_tests_properties(lcm_spy_type_discovery_procman PROPERTIES LABELS unit TIMEOUT 60)
