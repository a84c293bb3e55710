# procman: fingerprints, exec strings, process-set files, the deputy and
# sheriff in one process on memq://, and several processes inside `frontel isolated`.
frontel_add_test(procman_fingerprint_test SOURCES procman_fingerprint_test.cc LIBS procman_lcmtypes frontel_lcmtypes LABELS unit procman)
frontel_add_test(procman_config_test SOURCES procman_config_test.cc LIBS frontel::procman LABELS unit procman)
frontel_add_test(procman_output_logs_test SOURCES procman_output_logs_test.cc LIBS frontel::procman LABELS unit procman)
frontel_add_test(procman_usage_test SOURCES procman_usage_test.cc LIBS frontel::procman LABELS unit procman)
frontel_add_test(procman_deputy_test SOURCES procman_deputy_test.cc LIBS frontel::procman LABELS unit procman TIMEOUT 120)
frontel_add_test(procman_bus_test SOURCES procman_bus_test.cc LIBS frontel::procman LABELS bus procman TIMEOUT 120)
add_dependencies(procman_bus_test frontel-deputy frontel-sheriff frontel-bustool)
# The shipped process sets name programs of this build.
add_dependencies(procman_config_test frontel-bustool)
