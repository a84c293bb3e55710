# scripts/setup.sh must install every package whose files the build links,
# includes or runs (the test says which file and which package otherwise).
add_test(NAME setup_closure_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/setup_closure_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(setup_closure_test PROPERTIES LABELS unit TIMEOUT 120)
