// The Flamenco job type (farm/flamenco/cycles_filter_render.js) compiled as the Flamenco
// Manager compiles it, with its job-compiler globals (author, frameChunker, path, print)
// stood in for: the tasks it makes for a frame range, their commands and dependencies.
//
// usage: node test_flamenco_job.js JOB_TYPE.js CYCLES_FILTER
"use strict";
const assert = require("assert");
const fs = require("fs");
const nodePath = require("path");
const vm = require("vm");
const { execFileSync } = require("child_process");

const [jobTypeFile, cyclesFilter] = process.argv.slice(2);

// Flamenco's frameChunker: "1-10,12" in chunks of n frames, each as "a-b" or "a".
function frameChunker(frames, n) {
  const all = [];
  for (const part of String(frames).split(",")) {
    const [a, b] = part.trim().split("-").map(Number);
    for (let f = a; f <= (Number.isNaN(b) || b === undefined ? a : b); f++) all.push(f);
  }
  const chunks = [];
  for (let i = 0; i < all.length; i += n) {
    const c = all.slice(i, i + n);
    chunks.push(c.length === 1 ? `${c[0]}` : `${c[0]}-${c[c.length - 1]}`);
  }
  return chunks;
}

function makeContext() {
  class Task {
    constructor(name, type) { this.name = name; this.type = type; this.commands = []; this.deps = []; }
    addCommand(c) { this.commands.push(c); }
    addDependency(t) { this.deps.push(t); }
  }
  const ctx = {
    author: { Task: (n, t) => new Task(n, t), Command: (type, params) => ({ type, params }) },
    frameChunker,
    path: { join: nodePath.posix.join, dirname: nodePath.posix.dirname, basename: nodePath.posix.basename },
    print: () => {},
  };
  vm.createContext(ctx);
  vm.runInContext(fs.readFileSync(jobTypeFile, "utf8"), ctx, { filename: jobTypeFile });
  return ctx;
}

// Values made in the job type's context, as plain values of this one (for deepStrictEqual).
const plain = (x) => JSON.parse(JSON.stringify(x));

function compile(settings) {
  const ctx = makeContext();
  const job = { settings, tasks: [], addTask(t) { this.tasks.push(t); } };
  ctx.compileJob(job);
  return { ctx, job };
}

const { ctx, job } = compile({
  frames: "1-10", chunk_size: 4, denoise_shards: 3, filter: "auto", cycles_filter: cyclesFilter,
  render_output_path: "/farm/shot/frame_####", blendfile: "/farm/shot.blend",
});
const jobType = vm.runInContext("JOB_TYPE", ctx);
assert.ok(jobType.label.length > 0);
assert.ok(jobType.settings.some((s) => s.key === "denoise_shards"));
const renders = job.tasks.filter((t) => t.type === "blender");
const denoises = job.tasks.filter((t) => t.type === "misc");
assert.deepStrictEqual(renders.map((t) => t.name), ["render-1-4", "render-5-8", "render-9-10"]);
for (const r of renders) {
  const args = r.commands[0].params.args;
  assert.strictEqual(args[args.indexOf("--render-format") + 1], "OPEN_EXR_MULTILAYER");
  assert.strictEqual(args[args.indexOf("--render-output") + 1], "/farm/shot/frame_####");
}
assert.strictEqual(renders[1].commands[0].params.args.slice(-1)[0], "5..8");
assert.strictEqual(denoises.length, 3);
denoises.forEach((t, i) => {
  const c = t.commands[0];
  assert.strictEqual(c.type, "exec");
  assert.deepStrictEqual(plain(c.params.args.slice(0, 6)), ["/farm/shot/frame_####.exr", "--frames", "1-10", "--shard", `${i + 1}/3`, "--resume"]);
  assert.strictEqual(c.params.args.slice(-1)[0], "/farm/shot/denoised/frame_####.exr");
  assert.strictEqual(t.deps.length, renders.length);  // after every render task
});

// The denoise commands are ones cycles-filter accepts: its own parser checks them (a usage
// error exits 2; a missing frame, as here, exits 1).
for (const t of denoises) {
  let status = 0;
  try {
    execFileSync(t.commands[0].params.exe, t.commands[0].params.args, { stdio: "pipe" });
  } catch (e) {
    status = e.status;
    assert.match(String(e.stderr), /frame_0001\.exr: missing frame/);
  }
  assert.strictEqual(status, 1);
}

// A path without '#' gets Blender's four, and odd ranges keep every frame.
const second = compile({
  frames: "3, 5-7", chunk_size: 2, denoise_shards: 1, filter: "atrous", cycles_filter: cyclesFilter,
  render_output_path: "/r/out_", blendfile: "/r/a.blend",
}).job;
assert.deepStrictEqual(second.tasks.map((t) => t.name), ["render-3-5", "render-6-7", "denoise-1-of-1"]);
const dn = second.tasks[2].commands[0].params.args;
assert.strictEqual(dn[0], "/r/out_####.exr");
assert.strictEqual(dn[2], "3,5-7");
console.log("flamenco job type: ok");
