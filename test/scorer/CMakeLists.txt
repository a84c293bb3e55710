frontel_add_test(cpu_splatter_test SOURCES cpu_splatter_test.cc LIBS frontel_scorer LABELS unit)
