// three.js's GLTFLoader + AnimationMixer: world matrices of every node at the given times.
// usage: node anim.mjs FILE.gltf ANIMATION_INDEX t0,t1,...  (images dropped: no DOM needed)
import fs from 'fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
globalThis.self = globalThis;
globalThis.ProgressEvent = class { constructor(type, o) { this.type = type; Object.assign(this, o); } };
const [,, file, animIndex, timesArg] = process.argv;
let text = fs.readFileSync(file, 'utf8');
// drop images so no DOM is needed
const j = JSON.parse(text); delete j.images; delete j.textures; delete j.materials;
for (const m of j.meshes || []) for (const p of m.primitives) delete p.material;
const loader = new GLTFLoader();
loader.parse(JSON.stringify(j), '', (gltf) => {
  const clip = gltf.animations[Number(animIndex)];
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const action = mixer.clipAction(clip); action.play();
  const out = [];
  Promise.all(j.nodes.map((_, i) => gltf.parser.getDependency('node', i))).then(objs => {
    for (const t of timesArg.split(',').map(Number)) {
      mixer.setTime(t);
      gltf.scene.updateMatrixWorld(true);
      out.push(objs.map(o => o.matrixWorld.elements.slice()));
    }
    console.log(JSON.stringify(out));
  });
}, (e) => { console.error(String(e)); process.exit(1); });
