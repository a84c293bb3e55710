# frontel-foxglove: the WebSocket codec and server, the MCAP writer, the
# presentation, the generic JSON of every LCM type (unit); a real Foxglove
# client (@foxglove/ws-protocol under node) against the bridge on the bus,
# with the built-in page in headless Chromium (bus), and @mcap/core reading
# frontel-mcap's export of a recorded run (unit: no bus).
frontel_add_test(foxglove_test SOURCES foxglove_test.cc LIBS frontel_foxglove_service LABELS unit)
frontel_add_test(foxglove_bus_test SOURCES foxglove_bus_test.cc LIBS frontel::map_sync frontel::robot frontel_foxglove
                 opencv_imgcodecs LABELS bus TIMEOUT 300)
add_dependencies(foxglove_bus_test frontel-foxglove frontel-map)
frontel_add_test(mcap_export_test SOURCES mcap_export_test.cc LIBS frontel::map_sync frontel::robot frontel::sim_world
                 LABELS unit)
add_dependencies(mcap_export_test frontel-mcap)
