// Reference MikkTSpace tangents (the npm package "mikktspace": a WebAssembly build
// of a line-by-line port of Mikkelsen's genTangSpaceDefault) for the Python tests.
// Usage: node tests/mikktspace_reference.cjs IN OUT
// IN: little-endian float32, unindexed corners: 3n positions, 3n normals, 2n uvs
// (n corners, a multiple of 3), preceded by n as a uint32. OUT: 4n float32 tangents.
"use strict";
const fs = require("fs");
const { generateTangents } = require("mikktspace");

const buf = fs.readFileSync(process.argv[2]);
const n = buf.readUInt32LE(0);
const all = new Float32Array(buf.buffer.slice(buf.byteOffset + 4, buf.byteOffset + 4 + 32 * n));
const positions = all.slice(0, 3 * n);
const normals = all.slice(3 * n, 6 * n);
const uvs = all.slice(6 * n, 8 * n);
const tangents = generateTangents(positions, normals, uvs);
fs.writeFileSync(process.argv[3], Buffer.from(tangents.buffer, tangents.byteOffset, tangents.byteLength));
