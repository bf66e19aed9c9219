// SPDX-License-Identifier: GPL-3.0-or-later
//
// A Flamenco job type: render a Cycles animation in chunks of frames as multilayer EXRs,
// then denoise the frames with cycles-filter, in shards. Put this file in the Manager's
// `scripts/` folder (docs/farm.md).
//
// Each render task renders one chunk. The denoise tasks start once every render task is done:
// shard I of N denoises the I-th of N contiguous shares of all the frames (`--shard I/N`), so
// the shards can run on N workers at once, and a task that is run again skips the frames it
// has already written (`--resume`).

const JOB_TYPE = {
  label: "Cycles Render + cycles-filter",
  description: "Render frames as multilayer EXR, then denoise them with cycles-filter",
  settings: [
    { key: "frames", type: "string", required: true,
      eval: "f'{C.scene.frame_start}-{C.scene.frame_end}'",
      description: "Frames to render: '47', '1-30', '3, 5-10, 47-327'" },
    { key: "chunk_size", type: "int32", default: 4, description: "Frames rendered by one render task" },
    { key: "denoise_shards", type: "int32", default: 4, description: "Denoise tasks the frames are split between" },
    { key: "filter", type: "string", default: "auto", description: "cycles-filter --filter" },
    { key: "cycles_filter", type: "string", default: "cycles-filter",
      description: "The cycles-filter executable on the workers" },
    { key: "render_output_path", type: "string", subtype: "file_path", editable: false,
      eval: "str(Path(abspath(C.scene.render.filepath)))",
      description: "Where Blender writes the frames, with # for the frame number" },
    { key: "blendfile", type: "string", required: true, visible: "web", description: "The .blend to render" },
  ],
};

function compileJob(job) {
  const settings = job.settings;
  const renderOutput = blenderFramePattern(settings.render_output_path);
  const renders = authorRenderTasks(settings, renderOutput);
  for (const task of renders) job.addTask(task);
  for (const task of authorDenoiseTasks(settings, renderOutput, renders)) job.addTask(task);
}

// The path Blender writes: # marks the frame number (a path without any gets ####, as
// Blender does), and the extension is added.
function blenderFramePattern(p) {
  if (!p) throw "no render_output_path setting";
  let out = p.includes("#") ? p : p + "####";
  if (!out.toLowerCase().endsWith(".exr")) out += ".exr";
  return out;
}

// "1-10,12" -> "1-10,12" for cycles-filter; Blender's --render-frame wants "1..10,12".
function blenderRange(frames) {
  return String(frames).replace(/\s+/g, "").replaceAll("-", "..");
}

function authorRenderTasks(settings, renderOutput) {
  const tasks = [];
  for (const chunk of frameChunker(settings.frames, settings.chunk_size)) {
    const task = author.Task(`render-${chunk}`, "blender");
    task.addCommand(author.Command("blender-render", {
      exe: "{blender}",
      exeArgs: "{blenderArgs}",
      argsBefore: [],
      blendfile: settings.blendfile,
      args: [
        // The passes cycles-filter reads, and the format it needs (the add-on does the
        // same when it is enabled; here the denoise runs as its own tasks).
        "--python-expr",
        "import bpy\n" +
          "for l in bpy.context.scene.view_layers:\n" +
          "    l.cycles.denoising_store_passes = True\n" +
          "    l.use_pass_diffuse_direct = l.use_pass_diffuse_indirect = l.use_pass_diffuse_color = True\n" +
          "    l.use_pass_glossy_direct = l.use_pass_glossy_indirect = l.use_pass_glossy_color = True\n" +
          "    l.use_pass_transmission_direct = l.use_pass_transmission_indirect = True\n" +
          "    l.use_pass_transmission_color = l.use_pass_emit = l.use_pass_environment = True\n",
        "--render-output", renderOutput.slice(0, -4),
        "--render-format", "OPEN_EXR_MULTILAYER",
        "--render-frame", blenderRange(chunk),
      ],
    }));
    tasks.push(task);
  }
  return tasks;
}

function authorDenoiseTasks(settings, renderOutput, renders) {
  const tasks = [];
  const shards = Math.max(1, settings.denoise_shards | 0);
  const denoised = path.join(path.dirname(renderOutput), "denoised", path.basename(renderOutput));
  const frames = String(settings.frames).replace(/\s+/g, "");
  for (let i = 1; i <= shards; i++) {
    const task = author.Task(`denoise-${i}-of-${shards}`, "misc");
    task.addCommand(author.Command("exec", {
      exe: settings.cycles_filter,
      args: [renderOutput, "--frames", frames, "--shard", `${i}/${shards}`, "--resume",
             "--filter", settings.filter, "-q", "-o", denoised],
    }));
    for (const r of renders) task.addDependency(r);
    tasks.push(task);
  }
  return tasks;
}
