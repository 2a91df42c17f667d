// Streams for benchmarks/meshopt_bench.py, encoded by meshoptimizer, and meshoptimizer's own
// decoding throughput (npm, WebAssembly SIMD) on them.
//   node benchmarks/meshopt_bench.mjs OUTDIR [TOOLS]   -> OUTDIR/*.bin + OUTDIR/streams.json
import fs from 'node:fs';
import path from 'node:path';

const [outDir, tools = process.env.TOOLS || '/tmp/tools'] = process.argv.slice(2);
const { MeshoptEncoder: enc, MeshoptDecoder: dec } = await import(path.join(tools, 'node_modules/meshoptimizer/index.js'));
await enc.ready;
await dec.ready;
fs.mkdirSync(outDir, { recursive: true });

// A 224 x 224 grid (50,176 vertices, 99,458 triangles), vertex-cache optimised like gltfpack does.
const n = 224, nv = n * n;
let idx = [];
for (let y = 0; y + 1 < n; y++)
  for (let x = 0; x + 1 < n; x++) {
    const a = y * n + x;
    idx.push(a, a + 1, a + n, a + 1, a + n + 1, a + n);
  }
idx = Uint32Array.from(idx);
const [remap] = enc.reorderMesh(idx, true, false);
// Vertex: u16 position xyz + pad, oct-encoded normal (4 x i8), u16 uv, 4 x u8 joints, 4 x u8 weights = 24 bytes.
const verts = new Uint8Array(nv * 24);
const dv = new DataView(verts.buffer);
let seed = 7;
const rnd = () => ((seed = (seed * 1103515245 + 12345) >>> 0) / 4294967296);
for (let y = 0; y < n; y++)
  for (let x = 0; x < n; x++) {
    const o = remap[y * n + x] * 24;
    const h = Math.sin(x / 9) * Math.cos(y / 7);
    dv.setUint16(o, x * 292, true); dv.setUint16(o + 2, (h + 1) * 30000, true); dv.setUint16(o + 4, y * 292, true);
    dv.setInt8(o + 8, Math.round(Math.cos(x / 9) * 90)); dv.setInt8(o + 9, Math.round(Math.sin(y / 7) * 90)); dv.setInt8(o + 10, 127);
    dv.setUint16(o + 12, x * 292, true); dv.setUint16(o + 14, y * 292, true);
    verts[o + 16] = (x >> 4) & 31; verts[o + 17] = ((x >> 4) + 1) & 31;
    const w = Math.round(255 * ((x % 16) / 16)); verts[o + 20] = 255 - w; verts[o + 21] = w;
  }
const quats = new Float32Array(nv * 4);
for (let i = 0; i < nv; i++) {
  const t = i / 100, q = [Math.sin(t) * 0.3, Math.cos(t * 0.7) * 0.2, Math.sin(t * 0.3) * 0.1, 1];
  const l = Math.hypot(...q);
  q.forEach((c, k) => { quats[i * 4 + k] = c / l + (rnd() - 0.5) * 1e-4; });
}
const streams = {
  attributes_24: [verts, nv, 24, 'ATTRIBUTES', 'NONE'],
  quaternion_8: [enc.encodeFilterQuat(quats, nv, 8, 16), nv, 8, 'ATTRIBUTES', 'QUATERNION'],
  triangles_4: [new Uint8Array(idx.buffer), idx.length, 4, 'TRIANGLES', 'NONE'],
  indices_4: [new Uint8Array(idx.buffer), idx.length, 4, 'INDICES', 'NONE'],
};
const meta = {};
for (const [name, [raw, count, stride, mode, filter]] of Object.entries(streams)) {
  const encoded = enc.encodeGltfBuffer(raw, count, stride, mode, 0);
  fs.writeFileSync(path.join(outDir, name + '.bin'), encoded);
  const target = new Uint8Array(count * stride);
  let best = Infinity;
  for (let r = 0; r < 30; r++) {
    const t0 = process.hrtime.bigint();
    dec.decodeGltfBuffer(target, count, stride, encoded, mode, filter);
    best = Math.min(best, Number(process.hrtime.bigint() - t0) / 1e9);
  }
  fs.writeFileSync(path.join(outDir, name + '.npm.raw'), target);
  meta[name] = { count, byteStride: stride, mode, filter, encoded: encoded.length, npm_seconds: best };
}
fs.writeFileSync(path.join(outDir, 'streams.json'), JSON.stringify(meta, null, 1));
