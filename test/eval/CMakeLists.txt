# frontel-eval's metrics on known answers (no bus, no GL).
frontel_add_test(eval_metrics_test SOURCES eval_metrics_test.cc LIBS frontel_eval LABELS unit)
frontel_add_test(compare_test SOURCES compare_test.cc LIBS frontel_eval LABELS unit)
