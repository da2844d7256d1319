// Bundles three.js (pinned in package-lock.json) into ../../mpeg4fa/web/_vendor/ with its licence.
// Run by setup.py at build time (`npm ci && npm run build`), or by hand: `cd tools/web && npm ci && npm run build`.
import { build } from "esbuild";
import { copyFileSync, mkdirSync, readFileSync, writeFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const out = join(here, "..", "..", "mpeg4fa", "web", "_vendor");
mkdirSync(out, { recursive: true });
const three = JSON.parse(readFileSync(join(here, "node_modules", "three", "package.json"), "utf8"));
await build({
  entryPoints: [join(here, "entry.js")],
  bundle: true,
  format: "iife",
  minify: true,
  target: "es2020",
  legalComments: "none",
  banner: { js: `/* three.js ${three.version} (MIT, see LICENSE-three.txt), bundled by mpeg4fa tools/web */` },
  outfile: join(out, "three.bundle.js"),
});
copyFileSync(join(here, "node_modules", "three", "LICENSE"), join(out, "LICENSE-three.txt"));
writeFileSync(join(out, "vendor.json"), JSON.stringify({ three: three.version }) + "\n");
console.log(`three.js ${three.version} -> ${out}`);
