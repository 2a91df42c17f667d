// Independent engines for tests/test_retarget.py (three.js r160+, three-vrm 3):
//   node engine.mjs vrm VRM VRMA t0,t1,...       three-vrm: createVRMAnimationClip(VRMA, VRM), mixer
//                                                sampled; per humanoid bone its raw node's world
//                                                quaternion and position at each time
//   node engine.mjs gltf FILE ANIM t0,t1,...      three.js GLTFLoader + AnimationMixer on FILE's clip
//                                                ANIM (index): every node's world quaternion/position
//   node engine.mjs bvh FILE.bvh                  three.js BVHLoader: every bone's world position per frame
// Images and textures are dropped (no DOM in Node).
import fs from 'fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
globalThis.self = globalThis;
globalThis.ProgressEvent = class { constructor(type, o) { this.type = type; Object.assign(this, o); } };
console.warn = () => {};

function strip(j) {
  delete j.images; delete j.textures; delete j.samplers;
  const walk = (o) => {
    if (Array.isArray(o)) { o.forEach(walk); return; }
    if (o && typeof o === 'object') {
      for (const k of Object.keys(o)) {
        if (/texture$/i.test(k) || k === 'thumbnailImage') delete o[k]; else walk(o[k]);
      }
    }
  };
  walk(j.materials); walk(j.extensions);
  return j;
}

function readGltf(file) {
  const raw = fs.readFileSync(file);
  if (raw.readUInt32LE(0) !== 0x46546c67) return { json: strip(JSON.parse(raw.toString('utf8'))), bin: null };
  const n = raw.readUInt32LE(12);
  const json = strip(JSON.parse(raw.subarray(20, 20 + n).toString('utf8')));
  let bin = null;
  if (raw.length > 20 + n + 8) {
    const bn = raw.readUInt32LE(20 + n);
    bin = raw.subarray(28 + n, 28 + n + bn);
  }
  return { json, bin };
}

function toGlb({ json, bin }) {
  let js = Buffer.from(JSON.stringify(json), 'utf8');
  js = Buffer.concat([js, Buffer.alloc((4 - (js.length % 4)) % 4, 0x20)]);
  const parts = [Buffer.alloc(12), Buffer.alloc(8), js];
  parts[1].writeUInt32LE(js.length, 0); parts[1].writeUInt32LE(0x4e4f534a, 4);
  if (bin) {
    const pad = Buffer.concat([bin, Buffer.alloc((4 - (bin.length % 4)) % 4)]);
    const h = Buffer.alloc(8); h.writeUInt32LE(pad.length, 0); h.writeUInt32LE(0x004e4942, 4);
    parts.push(h, pad);
  }
  const total = parts.reduce((a, b) => a + b.length, 0);
  parts[0].writeUInt32LE(0x46546c67, 0); parts[0].writeUInt32LE(2, 4); parts[0].writeUInt32LE(total, 8);
  const b = Buffer.concat(parts);
  return b.buffer.slice(b.byteOffset, b.byteOffset + b.length);
}

function load(file, plugins = []) {
  const loader = new GLTFLoader();
  for (const p of plugins) loader.register(p);
  return new Promise((res, rej) => loader.parse(toGlb(readGltf(file)), '', res, rej));
}

function play(mixer, clip) {  // no wrap at the clip's end: the last key is the last frame
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce); action.clampWhenFinished = true; action.play();
}

const pose = (o) => {
  const q = new THREE.Quaternion(), p = new THREE.Vector3();
  o.getWorldQuaternion(q); o.getWorldPosition(p);
  return [q.toArray(), p.toArray()];
};

const [,, mode, ...args] = process.argv;
if (mode === 'vrm') {
  const { VRMLoaderPlugin } = await import('@pixiv/three-vrm');
  const { VRMAnimationLoaderPlugin, createVRMAnimationClip } = await import('@pixiv/three-vrm-animation');
  const [vrmFile, vrmaFile, times] = args;
  const g = await load(vrmFile, [(p) => new VRMLoaderPlugin(p)]);
  const a = await load(vrmaFile, [(p) => new VRMAnimationLoaderPlugin(p)]);
  const vrm = g.userData.vrm;
  const clip = createVRMAnimationClip(a.userData.vrmAnimations[0], vrm);
  const mixer = new THREE.AnimationMixer(vrm.scene);
  play(mixer, clip);
  const out = {};
  for (const t of times.split(',').map(Number)) {
    mixer.setTime(t);
    vrm.humanoid.update();
    vrm.scene.updateMatrixWorld(true);
    for (const bone of Object.keys(vrm.humanoid.humanBones)) {
      const node = vrm.humanoid.getRawBoneNode(bone);
      if (node) (out[bone] ??= []).push(pose(node));
    }
  }
  console.log(JSON.stringify(out));
} else if (mode === 'gltf') {
  const [file, anim, times] = args;
  const g = await load(file);
  const nodes = await g.parser.getDependencies('node');
  const mixer = new THREE.AnimationMixer(g.scene);
  play(mixer, g.animations[Number(anim)]);
  const out = nodes.map(() => []);
  for (const t of times.split(',').map(Number)) {
    mixer.setTime(t);
    g.scene.updateMatrixWorld(true);
    nodes.forEach((n, i) => out[i].push(pose(n)));
  }
  console.log(JSON.stringify(out));
} else if (mode === 'bvh') {
  const result = new BVHLoader().parse(fs.readFileSync(args[0], 'utf8'));
  const bones = result.skeleton.bones;
  const root = bones[0];
  const mixer = new THREE.AnimationMixer(root);
  play(mixer, result.clip);
  const frames = result.clip.tracks[0].times;
  const out = { names: bones.map((b) => b.name), frames: [] };
  for (const t of frames) {
    mixer.setTime(t);
    root.updateMatrixWorld(true);
    out.frames.push(bones.map((b) => b.getWorldPosition(new THREE.Vector3()).toArray()));
  }
  console.log(JSON.stringify(out));
} else {
  console.error('usage: node engine.mjs vrm|gltf|bvh ...'); process.exit(2);
}
