// The Khronos glTF-Validator on one file: prints its JSON report (issues.messages: code, pointer,
// severity) on stdout. External resources are read from the file's folder.
import { readFile } from "node:fs/promises";
import path from "node:path";
import validator from "gltf-validator";

const file = process.argv[2];
const bytes = new Uint8Array(await readFile(file));
const report = await validator.validateBytes(bytes, {
  uri: path.basename(file),
  maxIssues: 0,
  externalResourceFunction: async (uri) =>
    new Uint8Array(await readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)))),
});
process.stdout.write(JSON.stringify(report.issues));
