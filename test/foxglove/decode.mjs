// Decodes every message of the MCAP files given, as Foxglove does: @mcap/core's indexed
// reader, each channel's ros2msg schema parsed by @foxglove/rosmsg and its CDR messages by
// @foxglove/rosmsg2-serialization. Prints one JSON object: per topic the messages decoded
// and the first error of those that failed; exits 1 if any message failed.
//
//     node decode.mjs FILE.mcap [FILE.mcap ...]
import { open } from "node:fs/promises";

import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";

const decompressHandlers = await loadDecompressHandlers();
const topics = {};
let failed = 0;
for (const path of process.argv.slice(2)) {
  const handle = await open(path, "r");
  const reader = await McapIndexedReader.Initialize({
    readable: new FileHandleReadable(handle),
    decompressHandlers,
  });
  const readers = new Map();
  for (const [id, channel] of reader.channelsById) {
    const schema = reader.schemasById.get(channel.schemaId);
    try {
      const definitions = parse(new TextDecoder().decode(schema.data), { ros2: true });
      readers.set(id, new MessageReader(definitions));
    } catch (error) {
      readers.set(id, error);
    }
  }
  for await (const message of reader.readMessages()) {
    const channel = reader.channelsById.get(message.channelId);
    const entry = (topics[channel.topic] ??= { decoded: 0, failed: 0, error: null });
    const decoder = readers.get(message.channelId);
    try {
      if (decoder instanceof Error) throw decoder;
      decoder.readMessage(message.data);
      entry.decoded += 1;
    } catch (error) {
      entry.failed += 1;
      entry.error ??= String(error);
      failed += 1;
    }
  }
  await handle.close();
}
console.log(JSON.stringify({ topics, failed }));
process.exit(failed === 0 ? 0 : 1);
