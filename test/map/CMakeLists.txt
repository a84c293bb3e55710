# frontel-map: store, layouts, deltas, sync, snapshots, PLY; the bus test runs
# frontel-map in the namespace with nftables dropping 10% of the UDP packets.
frontel_add_test(map_store_test SOURCES map_store_test.cc LIBS frontel::map LABELS unit)
frontel_add_test(map_sync_test SOURCES map_sync_test.cc LIBS frontel::map LABELS unit)
frontel_add_test(map_change_test SOURCES map_change_test.cc LIBS frontel::map LABELS unit)
frontel_add_test(map_persistence_test SOURCES map_persistence_test.cc LIBS frontel::map LABELS unit)
add_dependencies(map_persistence_test frontel-map)
frontel_add_test(map_bus_test SOURCES map_bus_test.cc LIBS frontel::map_sync LABELS bus TIMEOUT 120)
add_dependencies(map_bus_test frontel-map)
