// Checks an MCAP recording of `vcm sim --record` with a reader we did not write (@mcap/core):
// it opens with McapIndexedReader (footer, summary, summary CRC), has chunk indexes and
// statistics, the messages read through the index number what the statistics say per channel,
// every message decodes as JSON with its schema's required keys, every foxglove.* schema is
// Foxglove's published one (@foxglove/schemas) and every other schema is a JSON Schema written
// out in the file. Usage: node mcap_check.mjs FILE.mcap [TOPIC...] (the topics that must be there)
// Prints one JSON line with what it saw; exit 0 when every check held, 1 otherwise.
import { McapIndexedReader } from "@mcap/core";
import { open } from "node:fs/promises";
import { createRequire } from "node:module";
const foxglove = createRequire(import.meta.url)("@foxglove/schemas/jsonschema");

const file = process.argv[2];
const wantTopics = process.argv.slice(3);
const seen = { chunks: 0, messages: 0, channels: {}, schemas: {}, metadata: [], errors: [] };
function check(cond, what) {
  if (!cond && seen.errors.length < 20) seen.errors.push(what);
}
function sameJson(a, b) {
  return JSON.stringify(a) === JSON.stringify(b);
}

const fh = await open(file, "r");
const size = (await fh.stat()).size;
const readable = {
  size: async () => BigInt(size),
  read: async (offset, length) => {
    const buf = Buffer.alloc(Number(length));
    const { bytesRead } = await fh.read(buf, 0, Number(length), Number(offset));
    if (bytesRead !== Number(length)) throw new Error(`short read at ${offset}`);
    return new Uint8Array(buf.buffer, buf.byteOffset, bytesRead);
  },
};
try {
  const reader = await McapIndexedReader.Initialize({ readable });
  const stats = reader.statistics;
  check(stats !== undefined, "no Statistics record in the summary");
  check(reader.chunkIndexes.length > 0, "no chunk index");
  seen.chunks = reader.chunkIndexes.length;
  check(stats && stats.chunkCount === reader.chunkIndexes.length, "statistics chunk count");
  check(stats && stats.channelCount === reader.channelsById.size, "statistics channel count");
  check(stats && stats.schemaCount === reader.schemasById.size, "statistics schema count");
  for (const ci of reader.chunkIndexes) {
    check(ci.messageIndexOffsets.size > 0 || ci.messageStartTime === 0n, "chunk without index");
  }
  // Schemas: Foxglove's published ones, or ours written out.
  const parsed = new Map();
  for (const [id, s] of reader.schemasById) {
    check(s.encoding === "jsonschema", `schema ${s.name}: encoding ${s.encoding}`);
    let js;
    try {
      js = JSON.parse(new TextDecoder().decode(s.data));
    } catch (e) {
      check(false, `schema ${s.name}: not JSON`);
      continue;
    }
    parsed.set(id, js);
    if (s.name.startsWith("foxglove.")) {
      const pub = foxglove[s.name.slice("foxglove.".length)];
      check(pub !== undefined, `schema ${s.name}: not a published Foxglove schema`);
      check(pub === undefined || sameJson(js, pub), `schema ${s.name}: not Foxglove's text`);
      seen.schemas[s.name] = "foxglove";
    } else {
      check(js.title === s.name && js.type === "object" && typeof js.properties === "object",
            `schema ${s.name}: not a JSON Schema object titled with its name`);
      seen.schemas[s.name] = "in file";
    }
  }
  const counts = new Map();
  const byTopic = new Map();
  for (const [id, ch] of reader.channelsById) {
    check(ch.messageEncoding === "json", `channel ${ch.topic}: encoding ${ch.messageEncoding}`);
    check(reader.schemasById.has(ch.schemaId), `channel ${ch.topic}: no schema`);
    counts.set(id, 0n);
    byTopic.set(ch.topic, id);
  }
  let last = -1n;
  for await (const m of reader.readMessages()) {
    counts.set(m.channelId, (counts.get(m.channelId) ?? 0n) + 1n);
    check(m.logTime >= last, "messages not in log-time order");
    last = m.logTime;
    const ch = reader.channelsById.get(m.channelId);
    let msg;
    try {
      msg = JSON.parse(new TextDecoder().decode(m.data));
    } catch (e) {
      check(false, `message on ${ch.topic}: not JSON`);
      continue;
    }
    const js = parsed.get(ch.schemaId);
    for (const k of js?.required ?? []) check(k in msg, `message on ${ch.topic}: no ${k}`);
    seen.messages++;
  }
  for (const [id, n] of counts) {
    const topic = reader.channelsById.get(id).topic;
    seen.channels[topic] = Number(n);
    check(stats && stats.channelMessageCounts.get(id) === n,
          `${topic}: ${n} messages read, statistics say ${stats?.channelMessageCounts.get(id)}`);
  }
  check(stats && BigInt(seen.messages) === stats.messageCount, "statistics message count");
  for (const t of wantTopics) check((seen.channels[t] ?? 0) > 0, `no message on ${t}`);
  for await (const md of reader.readMetadata()) seen.metadata.push(md.name);
  check(seen.metadata.includes("vcm.recording"), "no vcm.recording metadata");
} catch (e) {
  check(false, `@mcap/core: ${e.message}`);
}
await fh.close();
console.log(JSON.stringify(seen));
process.exit(seen.errors.length === 0 ? 0 : 1);
