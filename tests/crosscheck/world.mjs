import { NodeIO } from '@gltf-transform/core';
const io = new NodeIO();
const doc = await io.read(process.argv[2]);
const nodes = doc.getRoot().listNodes();
const out = nodes.map(n => Array.from(n.getWorldMatrix()));
console.log(JSON.stringify(out));
