# The layout's rule that services meet only on the bus, from the includes.
add_test(NAME service_edges_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/service_edges_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(service_edges_test PROPERTIES LABELS unit TIMEOUT 60)
