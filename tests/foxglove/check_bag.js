// Decode every message of an MCAP bag the way Foxglove does: its MCAP reader (CRCs checked), its
// ROS 2 message-definition parser and its CDR deserializer. Images must be consistent enough for
// the Image panel and marker arrays must decode for the 3D panel.
// Usage: node check_bag.js <file.mcap>; prints one line per topic as JSON, exits 1 on any failure.
"use strict";
const fs = require("fs");
const { McapStreamReader } = require("@mcap/core");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");

const BYTES_PER_PIXEL = { rgb8: 3, bgr8: 3, mono8: 1, "32FC1": 4 };

function describe(type, msg) {
  if (type === "sensor_msgs/msg/Image") {
    const bpp = BYTES_PER_PIXEL[msg.encoding];
    if (!bpp || msg.step !== msg.width * bpp || msg.data.length !== msg.height * msg.step) {
      throw new Error(`inconsistent ${msg.encoding} image ${msg.width}x${msg.height}, step ${msg.step}`);
    }
    return `${msg.encoding} ${msg.width}x${msg.height}`;
  }
  if (type === "visualization_msgs/msg/MarkerArray") return `${msg.markers.length} markers`;
  return "";
}

const reader = new McapStreamReader({ validateCrcs: true });
reader.append(fs.readFileSync(process.argv[2]));
const schemas = new Map();
const channels = new Map();
const decoders = new Map();
const topics = {};
const failures = {};
let profile = "";
let statistics = null;
let record;
while ((record = reader.nextRecord())) {
  if (record.type === "Header") profile = record.profile;
  else if (record.type === "Schema") schemas.set(record.id, record);
  else if (record.type === "Channel") channels.set(record.id, record);
  else if (record.type === "Statistics") statistics = Number(record.messageCount);
  else if (record.type === "Message") {
    const channel = channels.get(record.channelId);
    const schema = schemas.get(channel.schemaId);
    try {
      if (!decoders.has(channel.id)) {
        if (schema.encoding !== "ros2msg" || channel.messageEncoding !== "cdr") {
          throw new Error(`schema encoding ${schema.encoding}, message encoding ${channel.messageEncoding}`);
        }
        const text = new TextDecoder().decode(schema.data);
        decoders.set(channel.id, new MessageReader(parse(text, { ros2: true })));
      }
      const seen = topics[channel.topic] || { type: schema.name, messages: 0, sample: "" };
      seen.sample = describe(schema.name, decoders.get(channel.id).readMessage(record.data)) || seen.sample;
      seen.messages += 1;
      topics[channel.topic] = seen;
    } catch (error) {
      failures[channel.topic] = String(error);
    }
  }
}
console.log(JSON.stringify({ profile, statistics, topics, failures }));
process.exit(Object.keys(failures).length === 0 ? 0 : 1);
