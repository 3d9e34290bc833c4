// Read a KTX2 file with the npm package ktx-parse (Don McCurdy) and print what it saw as JSON:
// the header fields, the data format descriptor, the key/value data and each level's bytes (base64).
const fs = require("fs");
const { read } = require("ktx-parse");

const container = read(new Uint8Array(fs.readFileSync(process.argv[2])));
const decoder = new TextDecoder();
const keyValue = {};
for (const [key, value] of Object.entries(container.keyValue)) {
  keyValue[key] = typeof value === "string" ? value : decoder.decode(value);
}
console.log(
  JSON.stringify({
    vkFormat: container.vkFormat,
    typeSize: container.typeSize,
    pixelWidth: container.pixelWidth,
    pixelHeight: container.pixelHeight,
    pixelDepth: container.pixelDepth,
    layerCount: container.layerCount,
    faceCount: container.faceCount,
    supercompressionScheme: container.supercompressionScheme,
    dataFormatDescriptor: container.dataFormatDescriptor,
    keyValue,
    levels: container.levels.map((level) => ({
      uncompressedByteLength: level.uncompressedByteLength,
      data: Buffer.from(level.levelData).toString("base64"),
    })),
  })
);
