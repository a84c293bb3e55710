// Reads an MCAP file with @mcap/core (installed by scripts/setup.sh into
// test/node/node_modules): the whole file through McapStreamReader with CRC
// validation (every record, chunk and the data section), then the index
// through McapIndexedReader (footer, summary, chunk indexes, statistics) and
// every message by time through it; each message's JSON is validated against
// its channel's schema (ajv), and foxglove.* ones against @foxglove/schemas.
//
//   node mcap_check.js FILE.mcap OUT.json
//
// Writes the summary (statistics, per-topic counts and time ranges,
// schemas, errors) to OUT.json; exits 0 when no error was found.
"use strict";
const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const foxgloveSchemas = require("@foxglove/schemas/jsonschema");
const Ajv = require("ajv");

const [file, outFile] = process.argv.slice(2);
if (!file || !outFile) {
  console.error("usage: node mcap_check.js FILE.mcap OUT.json");
  process.exit(64);
}
const summary = { errors: [], stream: { records: {} }, topics: {}, schemas: {} };
const errors = summary.errors;

async function main() {
  const bytes = fs.readFileSync(file);
  const stream = new McapStreamReader({ validateCrcs: true });
  stream.append(new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength));
  let streamMessages = 0;
  for (let r; (r = stream.nextRecord()); ) {
    summary.stream.records[r.type] = (summary.stream.records[r.type] || 0) + 1;
    if (r.type === "Message") streamMessages += 1;
  }
  if (!stream.done()) errors.push(`stream reader: not done after the file (${stream.bytesRemaining()} bytes left)`);
  summary.stream.messages = streamMessages;

  const fd = fs.openSync(file, "r");
  const readable = {
    size: async () => BigInt(bytes.byteLength),
    read: async (offset, size) => {
      const buf = Buffer.alloc(Number(size));
      fs.readSync(fd, buf, 0, Number(size), Number(offset));
      return new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);
    },
  };
  const reader = await McapIndexedReader.Initialize({ readable });
  const st = reader.statistics;
  if (!st) errors.push("no Statistics record in the summary");
  summary.statistics = st && {
    messageCount: Number(st.messageCount),
    schemaCount: st.schemaCount,
    channelCount: st.channelCount,
    chunkCount: st.chunkCount,
    messageStartTime: String(st.messageStartTime),
    messageEndTime: String(st.messageEndTime),
  };
  summary.chunkIndexes = reader.chunkIndexes.length;
  summary.library = reader.header.library;
  const ajv = new Ajv({ strict: false });
  const validators = new Map();
  for (const [id, ch] of reader.channelsById) {
    const schema = reader.schemasById.get(ch.schemaId);
    if (!schema) {
      errors.push(`channel ${ch.topic}: schema ${ch.schemaId} missing`);
      continue;
    }
    summary.schemas[ch.topic] = { name: schema.name, encoding: schema.encoding, messageEncoding: ch.messageEncoding };
    const v = { topic: ch.topic, list: [] };
    try {
      v.list.push(["advertised", ajv.compile(JSON.parse(new TextDecoder().decode(schema.data)))]);
    } catch (e) {
      errors.push(`${ch.topic}: schema does not compile: ${e.message}`);
    }
    if (schema.name.startsWith("foxglove.")) {
      const theirs = foxgloveSchemas[schema.name.slice(9)];
      if (!theirs) errors.push(`${ch.topic}: @foxglove/schemas has no ${schema.name}`);
      else v.list.push(["@foxglove/schemas", ajv.compile(theirs)]);
    }
    validators.set(id, v);
  }
  let last = -1n;
  let indexed = 0;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    indexed += 1;
    if (m.logTime < last) errors.push(`message ${indexed}: log time ${m.logTime} before ${last}`);
    last = m.logTime;
    const v = validators.get(m.channelId);
    const t = (summary.topics[v ? v.topic : `#${m.channelId}`] = summary.topics[v ? v.topic : `#${m.channelId}`] || {
      count: 0,
      first: String(m.logTime),
    });
    t.count += 1;
    t.last = String(m.logTime);
    if (!v) continue;
    let msg;
    try {
      msg = JSON.parse(new TextDecoder().decode(m.data));
    } catch (e) {
      errors.push(`${v.topic}: not JSON: ${e.message}`);
      continue;
    }
    for (const [what, validate] of v.list) {
      if (!validate(msg) && errors.length < 50) errors.push(`${v.topic}: invalid against ${what}: ${ajv.errorsText(validate.errors)}`);
    }
    if (Array.isArray(msg.entities)) {
      t.entities = t.entities || {};
      for (const d of msg.deletions || []) delete t.entities[d.id];
      for (const e of msg.entities) t.entities[e.id] = { triangles: (e.triangles || []).map((x) => x.points.length), lines: (e.lines || []).map((x) => x.points.length), spheres: (e.spheres || []).length };
    }
  }
  summary.indexedMessages = indexed;
  if (st && Number(st.messageCount) !== indexed) errors.push(`statistics count ${st.messageCount} but ${indexed} messages read by index`);
  if (indexed !== streamMessages) errors.push(`${indexed} messages by index, ${streamMessages} by stream`);
}

main()
  .catch((e) => errors.push(`exception: ${e && e.stack ? e.stack : e}`))
  .finally(() => {
    fs.writeFileSync(outFile, JSON.stringify(summary, null, 1));
    process.exit(errors.length ? 1 : 0);
  });
