#pragma once
// services.frontel-foxglove in config/system.yaml.

#include <string>

#include "frontel/common/config_checks.h"
#include "frontel/foxglove/ws_server.h"
#include "frontel/map/sync_client.h"
#include "services/foxglove/service/bridge.h"

namespace frontel::foxglove {

struct FoxgloveParams {
  ServerParams server;
  BridgeParams bridge;
  map::SyncClientParams sync;
  /// The built-in page's files (index.html, viewer.js): relative to the
  /// config folder or absolute; "" = $FRONTEL_WEB_DIR, else
  /// ./services/foxglove/web, else that folder above the executable (the
  /// repository, for build*/bin), as shaders are found.
  std::string web_dir;
  /// Debian's libjs-three: three.min.js and examples/js/controls/OrbitControls.js.
  std::string three_js_dir = "/usr/share/javascript/three";

  template <class V>
  void Visit(V& v) {
    v("server", server, "the WebSocket/HTTP server");
    v("bridge", bridge, "what is shown and how often");
    v("sync", sync, "the map replica's sync client");
    v("web_dir", web_dir,
      "folder of the built-in page (index.html, viewer.js), relative to the config folder; \"\": "
      "$FRONTEL_WEB_DIR, ./services/foxglove/web or that folder above the executable");
    v("three_js_dir", three_js_dir, "three.js of Debian's libjs-three (three.min.js, examples/js/controls/)",
      config::NonEmpty());
  }
};

}  // namespace frontel::foxglove
