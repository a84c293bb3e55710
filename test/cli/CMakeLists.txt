# Every program's --help, -h and refusal of bad arguments, off the bus.
add_test(NAME programs_help_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/programs_help_test.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(programs_help_test PROPERTIES LABELS unit TIMEOUT 300)

# scripts/frame_cycles.sh (the demo's frame_cycles.md) on a log with known answers.
add_test(NAME frame_cycles_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/frame_cycles_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(frame_cycles_test PROPERTIES LABELS unit TIMEOUT 60)
