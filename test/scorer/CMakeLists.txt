frontel_add_test(scorer_cpu_splatter_test SOURCES cpu_splatter_test.cc LIBS frontel_scorer LABELS unit)
frontel_add_test(scorer_service_test SOURCES scorer_service_test.cc LIBS frontel_scorer_service LABELS unit TIMEOUT 60)
frontel_add_test(scorer_roll_sharing_test SOURCES roll_sharing_test.cc LIBS frontel_scorer frontel::tsdf LABELS unit TIMEOUT 60)
