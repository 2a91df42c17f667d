// Khronos glTF-Validator baseline for target 5: validate every file given on the command
// line (or listed, one per line, in @LISTFILE) with validateBytes, external resources read
// relative to each file. Prints "<files> <errors>" so the run can be checked.
// Usage: NODE_PATH=benchmarks/_data/node/node_modules node benchmarks/validator.js FILE...
"use strict";
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");

async function main() {
  let files = process.argv.slice(2);
  if (files.length === 1 && files[0].startsWith("@")) {
    files = fs.readFileSync(files[0].slice(1), "utf8").split("\n").filter(Boolean);
  }
  let errors = 0;
  for (const file of files) {
    const dir = path.dirname(file);
    try {
      const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
        uri: path.basename(file),
        maxIssues: 0,
        externalResourceFunction: (uri) => new Promise((resolve, reject) => {
          fs.readFile(path.join(dir, decodeURIComponent(uri)), (err, data) => err ? reject(err) : resolve(new Uint8Array(data)));
        }),
      });
      errors += report.issues.numErrors;
    } catch (e) {
      errors += 1;
    }
  }
  console.log(`${files.length} ${errors}`);
}
main();
