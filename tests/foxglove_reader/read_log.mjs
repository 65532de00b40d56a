// A session log read as Foxglove reads it: @mcap/core's indexed reader (chunk and message indexes), protobuf
// messages decoded by protobufjs from the FileDescriptorSet stored in the file. Prints a JSON report (tests/test_logs.py).
import { McapIndexedReader } from "@mcap/core";
import { decompress } from "fzstd";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import { open } from "node:fs/promises";

const path = process.argv[2];
const handle = await open(path, "r");
const size = BigInt((await handle.stat()).size);
const readable = {
  size: async () => size,
  read: async (offset, length) => {
    const buf = new Uint8Array(Number(length));
    await handle.read(buf, 0, Number(length), Number(offset));
    return buf;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
});
const decoders = new Map();
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  if (channel.messageEncoding === "protobuf") {
    const set = descriptor.FileDescriptorSet.decode(schema.data);
    const root = protobuf.Root.fromDescriptor(set);
    decoders.set(id, (d) => root.lookupType(schema.name).toObject(root.lookupType(schema.name).decode(d), { defaults: true }));
  } else if (channel.messageEncoding === "json") {
    decoders.set(id, (d) => JSON.parse(new TextDecoder().decode(d)));
  }
}
const counts = {};
const last = {};
for await (const message of reader.readMessages()) {
  const channel = reader.channelsById.get(message.channelId);
  const value = decoders.get(message.channelId)(message.data);
  counts[channel.topic] = (counts[channel.topic] ?? 0) + 1;
  last[channel.topic] = value;
}
const tf = last["/tf"].transforms;
const sphere = last["/scene/strain_sphere"].entities[0];
const colours = sphere.triangles[0].colors;
console.log(JSON.stringify({
  counts,
  tf_frames: tf.map((t) => `${t.parent_frame_id ?? t.parentFrameId}->${t.child_frame_id ?? t.childFrameId}`),
  sphere_points: sphere.triangles[0].points.length,
  colours_in_range: colours.every((c) => [c.r, c.g, c.b, c.a].every((v) => v >= 0 && v <= 1)),
  pose: last["/arm/actual"].pose,
  strain: last["/strain"],
}));
