// The built-in view of frontel-foxglove: connects to the same WebSocket as
// Foxglove (subprotocol foxglove.websocket.v1), subscribes to the scene
// topics and TASK_STATUS, and draws the foxglove.SceneUpdate entities
// (triangle lists, lines, spheres, cubes, cylinders) with three.js, the arm's
// links placed by /tf. window.frontelView holds counters the browser test reads.
"use strict";

const SCENE_TOPICS = ["/map", "/pois", "/tsdf_volume", "/views", "/camera_path", "/robot"];
const STATE_NAMES = ["invalid", "idle", "initialising", "scoring", "moving", "observing", "paused", "done", "failed"];
const view = (window.frontelView = { messages: 0, entities: 0, triangles: 0, blocks: 0 });
let userMoved = false;  // once the user orbits, the camera is theirs

const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setClearColor(0x20232a);
document.getElementById("view").appendChild(renderer.domElement);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(50, 1, 0.01, 100);
camera.up.set(0, 0, 1);  // frontel's world: z up
camera.position.set(2.0, -2.0, 1.6);
const controls = new THREE.OrbitControls(camera, renderer.domElement);
controls.target.set(0.6, 0, 0.3);
controls.update();
controls.addEventListener("start", () => (userMoved = true));
scene.add(new THREE.AmbientLight(0xffffff, 0.55));
const sun = new THREE.DirectionalLight(0xffffff, 0.6);
sun.position.set(1, -2, 3);
scene.add(sun);
const grid = new THREE.GridHelper(4, 40, 0x3a3f4a, 0x2c3038);
grid.rotation.x = Math.PI / 2;
scene.add(grid);

const frames = new Map();  // frame id -> Object3D placed by /tf (world is the scene)
function frame(id) {
  if (!id || id === "world") return scene;
  if (!frames.has(id)) {
    const f = new THREE.Group();
    f.matrixAutoUpdate = false;
    f.visible = false;  // until its transform arrives
    scene.add(f);
    frames.set(id, f);
  }
  return frames.get(id);
}

function color(c) { return new THREE.Color(c.r, c.g, c.b); }
function material(c, kind) {
  const transparent = c.a < 0.999;
  const opts = { color: color(c), transparent, opacity: c.a, side: THREE.DoubleSide, depthWrite: !transparent };
  return kind === "basic" ? new THREE.MeshBasicMaterial(opts) : new THREE.MeshLambertMaterial(opts);
}
function place(object, pose) {
  const p = pose.position, q = pose.orientation;
  object.position.set(p.x, p.y, p.z);
  object.quaternion.set(q.x, q.y, q.z, q.w);
}

function buildEntity(e) {
  const g = new THREE.Group();
  for (const t of e.triangles) {
    const positions = new Float32Array(t.points.length * 3);
    t.points.forEach((p, i) => positions.set([p.x, p.y, p.z], 3 * i));
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
    geometry.computeVertexNormals();
    const mesh = new THREE.Mesh(geometry, material(t.color));
    place(mesh, t.pose);
    g.add(mesh);
    view.triangles += t.points.length / 3;
  }
  for (const l of e.lines) {
    const positions = new Float32Array(l.points.length * 3);
    l.points.forEach((p, i) => positions.set([p.x, p.y, p.z], 3 * i));
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
    let mat;
    if (l.colors.length === l.points.length) {
      const colors = new Float32Array(l.colors.length * 3);
      l.colors.forEach((c, i) => colors.set([c.r, c.g, c.b], 3 * i));
      geometry.setAttribute("color", new THREE.BufferAttribute(colors, 3));
      mat = new THREE.LineBasicMaterial({ vertexColors: THREE.VertexColors });
    } else {
      mat = new THREE.LineBasicMaterial({ color: color(l.color) });
    }
    const line = l.type === 2 ? new THREE.LineSegments(geometry, mat) : l.type === 1 ? new THREE.LineLoop(geometry, mat) : new THREE.Line(geometry, mat);
    place(line, l.pose);
    g.add(line);
  }
  for (const s of e.spheres) {
    const mesh = new THREE.Mesh(new THREE.SphereGeometry(0.5, 24, 16), material(s.color));
    place(mesh, s.pose);
    mesh.scale.set(s.size.x, s.size.y, s.size.z);
    g.add(mesh);
  }
  for (const c of e.cubes) {
    const mesh = new THREE.Mesh(new THREE.BoxGeometry(1, 1, 1), material(c.color));
    place(mesh, c.pose);
    mesh.scale.set(c.size.x, c.size.y, c.size.z);
    g.add(mesh);
  }
  for (const c of e.cylinders) {
    const geometry = new THREE.CylinderGeometry(0.5, 0.5, 1, 20);
    geometry.rotateX(Math.PI / 2);  // three's cylinders run along y, Foxglove's along z
    const mesh = new THREE.Mesh(geometry, material(c.color));
    place(mesh, c.pose);
    mesh.scale.set(c.size.x, c.size.y, c.size.z);
    g.add(mesh);
  }
  return g;
}

const entities = new Map();  // topic + "\n" + id -> Object3D
function dispose(object) {
  object.traverse((o) => {
    if (o.geometry) o.geometry.dispose();
    if (o.material) o.material.dispose();
  });
  object.parent && object.parent.remove(object);
}
const mapCounts = new Map();  // block id -> [surfels, frontels]
function onSceneUpdate(topic, msg) {
  for (const d of msg.deletions) {
    const key = topic + "\n" + d.id;
    if (d.type === 1) {
      for (const [k, o] of entities) if (k.startsWith(topic + "\n")) { dispose(o); entities.delete(k); }
      if (topic === "/map") mapCounts.clear();
    } else if (entities.has(key)) {
      dispose(entities.get(key));
      entities.delete(key);
      if (topic === "/map") mapCounts.delete(d.id);
    }
  }
  for (const e of msg.entities) {
    const key = topic + "\n" + e.id;
    if (entities.has(key)) dispose(entities.get(key));
    const object = buildEntity(e);
    frame(e.frame_id).add(object);
    entities.set(key, object);
    if (topic === "/map") {
      const meta = Object.fromEntries(e.metadata.map((kv) => [kv.key, kv.value]));
      mapCounts.set(e.id, [Number(meta.surfels || 0), Number(meta.frontels || 0), Number(meta.map_version || 0)]);
    }
  }
  view.entities = entities.size;
  if (topic === "/map") {
    let s = 0, f = 0, v = 0;
    for (const [a, b, c] of mapCounts.values()) { s += a; f += b; v = Math.max(v, c); }
    view.blocks = mapCounts.size;
    document.getElementById("map").textContent = `${mapCounts.size} blocks, ${s} surfels, ${f} frontels (version ${v})`;
    if (!userMoved && mapCounts.size > 0) frameMap();
  }
}

// Keeps the whole map in view as it grows, until the user moves the camera.
function frameMap() {
  const box = new THREE.Box3();
  for (const [k, o] of entities) if (k.startsWith("/map\n")) box.expandByObject(o);
  if (box.isEmpty()) return;
  const center = box.getCenter(new THREE.Vector3()), size = Math.max(box.getSize(new THREE.Vector3()).length(), 0.3);
  controls.target.copy(center);
  camera.position.set(center.x - 0.5 * size, center.y - 1.1 * size, center.z + 0.9 * size);
  controls.update();
}

function onTransforms(msg) {
  for (const t of msg.transforms) {
    if (t.parent_frame_id !== "world") continue;
    const f = frame(t.child_frame_id);
    const m = new THREE.Matrix4();
    m.compose(new THREE.Vector3(t.translation.x, t.translation.y, t.translation.z),
              new THREE.Quaternion(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w), new THREE.Vector3(1, 1, 1));
    f.matrix.copy(m);
    f.visible = true;
  }
}

function onTaskStatus(s) {
  document.getElementById("task").textContent = `${s.task_id || "–"}: ${STATE_NAMES[s.state] || s.state}`;
  document.getElementById("iteration").textContent = `${s.iteration} of ${s.max_iterations}`;
  document.getElementById("gain").textContent = s.best_gain === null ? "–" : Number(s.best_gain).toPrecision(3);
  document.getElementById("pois").textContent = s.pois.map((p) => p.name).join(", ") || "–";
  document.getElementById("message").textContent = s.message;
}

function connect() {
  const ws = new WebSocket(`ws://${location.host}/`, ["foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  const topicOf = new Map();  // subscription id -> topic
  let nextSubscription = 1;
  ws.onopen = () => (document.getElementById("connection").textContent = "connected");
  ws.onclose = () => {
    document.getElementById("connection").textContent = "disconnected, retrying…";
    setTimeout(connect, 2000);
  };
  ws.onmessage = (event) => {
    if (typeof event.data === "string") {
      const msg = JSON.parse(event.data);
      if (msg.op !== "advertise") return;
      const subscriptions = [];
      for (const ch of msg.channels) {
        if (SCENE_TOPICS.includes(ch.topic) || ch.topic === "/tf" || ch.topic === "TASK_STATUS") {
          const id = nextSubscription++;
          topicOf.set(id, ch.topic);
          subscriptions.push({ id, channelId: ch.id });
        }
      }
      if (subscriptions.length) ws.send(JSON.stringify({ op: "subscribe", subscriptions }));
      return;
    }
    const data = new DataView(event.data);
    if (data.getUint8(0) !== 1) return;  // MessageData only
    const topic = topicOf.get(data.getUint32(1, true));
    const msg = JSON.parse(new TextDecoder().decode(new Uint8Array(event.data, 13)));
    view.messages += 1;
    if (topic === "/tf") onTransforms(msg);
    else if (topic === "TASK_STATUS") onTaskStatus(msg);
    else if (topic) onSceneUpdate(topic, msg);
  };
}

function resize() {
  const w = window.innerWidth, h = window.innerHeight;
  renderer.setSize(w, h);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
window.addEventListener("resize", resize);
resize();
(function animate() {
  requestAnimationFrame(animate);
  renderer.render(scene, camera);
})();
connect();
