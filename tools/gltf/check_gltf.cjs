// Validate glTF/GLB files with the Khronos glTF validator (npm gltf-validator).
// Usage: node check_gltf.cjs FILE.glb|FILE.gltf ...
// Prints one JSON line per file: {file, numErrors, numWarnings, numInfos, hasMorphTargets, animationCount,
// messages}; exit status 1 when any file has errors, 2 on a usage or read error.
"use strict";
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");

async function check(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const dir = path.dirname(file);
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 200,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.join(dir, decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
  });
  const { numErrors, numWarnings, numInfos, messages } = report.issues;
  const info = report.info || {};
  return {
    file, numErrors, numWarnings, numInfos,
    hasMorphTargets: !!info.hasMorphTargets, animationCount: info.animationCount || 0,
    messages,
  };
}

(async () => {
  const files = process.argv.slice(2);
  if (!files.length) {
    console.error("usage: node check_gltf.cjs FILE.glb ...");
    process.exit(2);
  }
  let bad = 0;
  for (const f of files) {
    try {
      const r = await check(f);
      console.log(JSON.stringify(r));
      if (r.numErrors) bad = 1;
    } catch (e) {
      console.error(`${f}: ${e}`);
      process.exit(2);
    }
  }
  process.exitCode = bad;
})();
