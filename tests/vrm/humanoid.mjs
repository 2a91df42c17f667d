// Print the humanoid map three-vrm reads from a .vrm (VRM 1.0 or 0.x) or .vrma file:
// {"source": "vrm" | "vrma", "bones": {boneName: glTF node index}}. Usage: node humanoid.mjs FILE
// Images, textures, materials and meshes are stripped first (Node has no image decoder; the
// humanoid map does not depend on them); three-vrm's loader plugins do the rest.
import { readFileSync } from "node:fs";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { VRMLoaderPlugin } from "@pixiv/three-vrm";
import { VRMAnimationLoaderPlugin } from "@pixiv/three-vrm-animation";

const data = readFileSync(process.argv[2]);
const jsonLength = data.readUInt32LE(12);
const json = JSON.parse(data.subarray(20, 20 + jsonLength).toString("utf8"));
const isAnimation = json.extensions && json.extensions.VRMC_vrm_animation;
for (const key of ["images", "textures", "samplers", "materials"]) delete json[key];
if (!isAnimation) {
  for (const key of ["meshes", "skins", "animations", "accessors", "bufferViews", "buffers"]) delete json[key];
  for (const n of json.nodes || []) { delete n.mesh; delete n.skin; }
  const v1 = json.extensions.VRMC_vrm, v0 = json.extensions.VRM;
  if (v1) json.extensions.VRMC_vrm = { specVersion: v1.specVersion, meta: { ...v1.meta, thumbnailImage: undefined }, humanoid: v1.humanoid };
  if (v0) json.extensions.VRM = { exporterVersion: v0.exporterVersion, specVersion: v0.specVersion, meta: { ...v0.meta, texture: undefined }, humanoid: v0.humanoid };
  json.extensionsUsed = (json.extensionsUsed || []).filter((e) => e === "VRMC_vrm" || e === "VRM");
}
const loader = new GLTFLoader();
let animationPlugin = null;
loader.register((parser) => new VRMLoaderPlugin(parser));
loader.register((parser) => (animationPlugin = new VRMAnimationLoaderPlugin(parser)));
const origWarn = console.warn;
console.warn = (...a) => process.stderr.write(a.join(" ") + "\n");
// a clip keeps its binary chunk: parse the GLB as it is (it has no images)
const input = isAnimation ? data.buffer.slice(data.byteOffset, data.byteOffset + data.length) : JSON.stringify(json);
loader.parse(input, "", (gltf) => {
  const out = {};
  if (gltf.userData.vrm) {
    const humanoid = gltf.userData.vrm.humanoid;
    for (const [bone, hb] of Object.entries(humanoid.humanBones)) {
      const node = humanoid.getRawBoneNode(bone);
      if (!node) continue;
      const assoc = gltf.parser.associations.get(node);
      out[bone] = assoc ? assoc.nodes : null;
    }
    console.log(JSON.stringify({ source: "vrm", bones: out }));
  } else if (gltf.userData.vrmAnimations && gltf.userData.vrmAnimations.length) {
    const anim = gltf.userData.vrmAnimations[0];
    const map = animationPlugin._createNodeMap(json.extensions.VRMC_vrm_animation).humanoidIndexToName;
    for (const [node, bone] of map) out[bone] = node;
    const tracks = [...anim.humanoidTracks.rotation.keys(), ...anim.humanoidTracks.translation.keys()];
    console.log(JSON.stringify({ source: "vrma", bones: out, tracks: [...new Set(tracks)].sort() }));
  } else {
    console.log(JSON.stringify({ source: null, bones: {} }));
  }
  console.warn = origWarn;
}, (err) => { console.error(String(err && err.stack || err)); process.exit(1); });
