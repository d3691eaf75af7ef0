// SPDX-License-Identifier: GPL-3.0-or-later
// Flamenco 3 custom job type: a bingrasp dataset rendered in ranges of scenes.
// Put this file in the Manager's `scripts/` folder; every Worker needs bingrasp and bpy 5.0.1 in `python`.
// Each task renders one contiguous range of scene indices with `python -m bingrasp.farm chunk` (fresh bpy
// processes); the last task runs the plain command over the whole range, after all the others: it skips the
// complete scenes and writes dataset.json and index.sqlite as one machine would.

const JOB_TYPE = {
  label: "bingrasp scenes",
  description: "Annotated bin-picking scenes (bingrasp headless/generate.py), in ranges of scene indices",
  settings: [
    { key: "python", type: "string", required: true, default: "python",
      description: "Interpreter with bingrasp and bpy 5.0.1 on the Workers" },
    { key: "library", type: "string", subtype: "dir_path", required: true, description: "Grasp library folder" },
    { key: "out", type: "string", subtype: "dir_path", required: true, description: "Dataset folder (shared storage)" },
    { key: "scenes", type: "string", required: true, default: "0-11",
      description: "Scene indices FIRST-LAST, both included" },
    { key: "chunk_size", type: "int32", required: true, default: 4, description: "Scenes per task" },
    { key: "recycle_after", type: "int32", required: true, default: 4, description: "A fresh bpy process after this many scenes" },
    { key: "seed", type: "int32", required: true, default: 0, description: "Run seed" },
    { key: "render_preset", type: "string", required: true, default: "quick",
      choices: ["quick", "final", "eevee", "preview", "labels"], description: "Render preset" },
  ],
};

// "4-7" -> [4, 8]; "8" -> [8, 9] (half-open, as bingrasp.farm.ranges)
function parseSceneRange(text) {
  const m = /^\s*(\d+)\s*(?:-\s*(\d+))?\s*$/.exec(String(text));
  if (!m) throw `scenes ${JSON.stringify(text)}: write FIRST-LAST (both included, e.g. 0-11) or one index`;
  const first = parseInt(m[1], 10);
  const last = m[2] === undefined ? first : parseInt(m[2], 10);
  if (last < first) throw `scenes ${JSON.stringify(text)}: need FIRST <= LAST`;
  return [first, last + 1];
}

function formatSceneRange(first, end) {
  return end - first === 1 ? `${first}` : `${first}-${end - 1}`;
}

function chunkCommand(settings, range, recycleAfter) {
  const args = ["-m", "bingrasp.farm", "chunk", "--range", range];
  if (recycleAfter) args.push("--recycle-after", `${recycleAfter}`);
  args.push("--out", settings.out, "--", "--library", settings.library, "--seed", `${settings.seed}`,
            "--preset", settings.render_preset);
  return author.Command("exec", { exe: settings.python, args: args });
}

function compileJob(job) {
  const settings = job.settings;
  const [first, end] = parseSceneRange(settings.scenes);
  const size = settings.chunk_size;
  if (!(size >= 1)) throw `chunk_size ${size}: must be at least 1`;
  const renders = [];
  for (let a = first; a < end; a += size) {
    const range = formatSceneRange(a, Math.min(a + size, end));
    const task = author.Task(`scenes ${range}`, "misc");
    task.addCommand(chunkCommand(settings, range, settings.recycle_after));
    job.addTask(task);
    renders.push(task);
  }
  const finish = author.Task("finish: index and dataset.json", "misc");
  finish.addCommand(chunkCommand(settings, formatSceneRange(first, end), 0));
  for (const task of renders) finish.addDependency(task);
  job.addTask(finish);
}
