// A real Foxglove client against frontel-foxglove: @foxglove/ws-protocol's
// FoxgloveClient over the `ws` package (both installed by scripts/setup.sh
// into test/node/node_modules; nothing is fetched here).
//
//   node ws_client_check.js URL OUT.json NEED_TOPIC,... TIMEOUT_S
//
// Receives serverInfo and the advertisements; checks each foxglove.*
// channel's schema against @foxglove/schemas' JSON schema of that name
// (every property we declare exists there with the same type, every field
// it requires is declared) and that every advertised schema compiles (ajv);
// subscribes to every channel and validates each message against
// @foxglove/schemas' schema (foxglove.*) and against the advertised schema.
// Writes a summary to OUT.json and exits 0 once every NEED_TOPIC had a valid
// message (1 on a schema or validation error, 2 on timeout).
"use strict";
const fs = require("fs");
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const foxgloveSchemas = require("@foxglove/schemas/jsonschema");
const Ajv = require("ajv");

const [url, outFile, needArg, timeoutArg] = process.argv.slice(2);
if (!url || !outFile) {
  console.error("usage: node ws_client_check.js URL OUT.json NEED_TOPIC,... TIMEOUT_S");
  process.exit(64);
}
const need = (needArg || "").split(",").filter((t) => t.length > 0);
const timeoutS = Number(timeoutArg || 30);

const ajv = new Ajv({ strict: false, allErrors: false });
const summary = { serverInfo: null, channels: [], messages: {}, samples: {}, entities: {}, errors: [] };
const validators = new Map(); // channel id -> {topic, official, advertised}

function officialSchema(schemaName) {
  if (!schemaName.startsWith("foxglove.")) return null;
  return foxgloveSchemas[schemaName.slice("foxglove.".length)] || null;
}

// Our schema must describe a subset of theirs: same types, no invented fields,
// every required field of theirs declared.
function compatible(ours, theirs, path, problems) {
  if (theirs.oneOf) {
    const allowed = new Set(theirs.oneOf.map((o) => o.const));
    if (!ours.oneOf) problems.push(`${path}: an enum there, not here`);
    else for (const o of ours.oneOf) if (!allowed.has(o.const)) problems.push(`${path}: value ${o.const} not in their enum`);
    return;
  }
  if (theirs.type !== ours.type) {
    problems.push(`${path}: type ${JSON.stringify(ours.type)} here, ${JSON.stringify(theirs.type)} there`);
    return;
  }
  if (theirs.type === "object") {
    const tp = theirs.properties || {};
    const op = ours.properties || {};
    for (const key of Object.keys(op)) {
      if (!(key in tp)) problems.push(`${path}.${key}: not a field of ${theirs.title || "theirs"}`);
      else compatible(op[key], tp[key], `${path}.${key}`, problems);
    }
    for (const key of theirs.required || []) {
      if (!(key in op)) problems.push(`${path}.${key}: required there, not declared here`);
    }
  } else if (theirs.type === "array") {
    compatible(ours.items || {}, theirs.items || {}, `${path}[]`, problems);
  } else if (theirs.contentEncoding && ours.contentEncoding !== theirs.contentEncoding) {
    problems.push(`${path}: contentEncoding ${ours.contentEncoding} here, ${theirs.contentEncoding} there`);
  }
}

function finish(code) {
  summary.exitCode = code;
  fs.writeFileSync(outFile, JSON.stringify(summary, null, 1));
  process.exit(code);
}

const timer = setTimeout(() => {
  summary.errors.push(`timeout after ${timeoutS} s; missing: ${need.filter((t) => !done(t)).join(", ")}`);
  finish(2);
}, timeoutS * 1000);

function done(topic) {
  const m = summary.messages[topic];
  return m && m.valid > 0;
}

const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
client.on("error", (e) => {
  summary.errors.push(`client error: ${e && e.message ? e.message : String(e)}`);
});
client.on("close", () => {
  summary.errors.push("connection closed by the server");
  clearTimeout(timer);
  finish(1);
});
client.on("serverInfo", (info) => {
  summary.serverInfo = info;
});
client.on("status", (s) => summary.errors.push(`server status ${s.level}: ${s.message}`));
client.on("advertise", (channels) => {
  for (const ch of channels) {
    const entry = { id: ch.id, topic: ch.topic, encoding: ch.encoding, schemaName: ch.schemaName, schemaEncoding: ch.schemaEncoding, problems: [] };
    let advertised = null;
    try {
      advertised = ajv.compile(JSON.parse(ch.schema));
    } catch (e) {
      entry.problems.push(`advertised schema does not compile: ${e.message}`);
    }
    const theirs = officialSchema(ch.schemaName);
    let official = null;
    if (ch.schemaName.startsWith("foxglove.")) {
      if (!theirs) entry.problems.push(`@foxglove/schemas has no ${ch.schemaName}`);
      else {
        official = ajv.compile(theirs);
        compatible(JSON.parse(ch.schema), theirs, ch.schemaName, entry.problems);
        if (JSON.parse(ch.schema).title !== theirs.title) entry.problems.push(`title ${JSON.parse(ch.schema).title} is not ${theirs.title}`);
      }
    }
    if (ch.encoding !== "json" || ch.schemaEncoding !== "jsonschema") entry.problems.push("not json/jsonschema");
    summary.channels.push(entry);
    if (entry.problems.length) summary.errors.push(...entry.problems.map((p) => `${ch.topic}: ${p}`));
    validators.set(ch.id, { topic: ch.topic, official, advertised });
    client.subscribe(ch.id);
  }
});
const subscriptions = new Map();
const origSubscribe = client.subscribe.bind(client);
client.subscribe = (channelId) => {
  const id = origSubscribe(channelId);
  subscriptions.set(id, channelId);
  return id;
};
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const v = validators.get(subscriptions.get(subscriptionId));
  if (!v) {
    summary.errors.push(`message for unknown subscription ${subscriptionId}`);
    return;
  }
  const m = (summary.messages[v.topic] = summary.messages[v.topic] || { count: 0, valid: 0, bytes: 0, firstTimestampNs: String(timestamp) });
  m.count += 1;
  m.bytes += data.byteLength;
  let msg;
  try {
    msg = JSON.parse(new TextDecoder().decode(data));
  } catch (e) {
    summary.errors.push(`${v.topic}: message is not JSON: ${e.message}`);
    return;
  }
  let ok = true;
  for (const [what, validate] of [["@foxglove/schemas", v.official], ["advertised", v.advertised]]) {
    if (validate && !validate(msg)) {
      ok = false;
      if (summary.errors.length < 50) summary.errors.push(`${v.topic}: invalid against the ${what} schema: ${ajv.errorsText(validate.errors)}`);
    }
  }
  if (ok) m.valid += 1;
  // Keep the richest sample of each topic (the latest, for SceneUpdates the
  // one with the most entities) for the C++ side's known-answer checks.
  const prev = summary.samples[v.topic];
  if (!prev || !Array.isArray(msg.entities) || msg.entities.length >= (prev.entities || []).length) summary.samples[v.topic] = msg;
  // The scene as a viewer holds it: per SceneUpdate topic, entity by id.
  if (Array.isArray(msg.entities)) {
    const scene = (summary.entities[v.topic] = summary.entities[v.topic] || {});
    for (const d of msg.deletions || []) delete scene[d.id];
    for (const e of msg.entities) scene[e.id] = e;
  }
  if (summary.errors.length > 0) {
    clearTimeout(timer);
    finish(1);
  }
  if (need.every(done)) {
    clearTimeout(timer);
    finish(0);
  }
});
