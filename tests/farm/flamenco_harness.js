// Runs a Flamenco job type's compileJob against stand-ins for Flamenco's objects (author, job, print)
// and prints the tasks it made as JSON: node flamenco_harness.js JOBTYPE.js SETTINGS_JSON
"use strict";
const fs = require("fs");
const vm = require("vm");

const [script, settingsJson] = process.argv.slice(2);
const tasks = [];
const author = {
  Task(name, type) {
    const task = { name, type, commands: [], dependencies: [] };
    task.addCommand = (cmd) => { task.commands.push(cmd); };
    task.addDependency = (other) => { task.dependencies.push(other.name); };
    return task;
  },
  Command(type, parameters) { return { type, parameters }; },
};
const job = { name: "test job", settings: JSON.parse(settingsJson), addTask(task) { tasks.push(task); } };
const context = vm.createContext({ author, print: () => {}, alert: () => {} });
// top-level const bindings are not properties of the global object: export them the way Flamenco's goja reads them
const source = fs.readFileSync(script, "utf8") + "\n;globalThis.JOB_TYPE = JOB_TYPE;\n";
vm.runInContext(source, context, { filename: script });
if (typeof context.JOB_TYPE !== "object" || !Array.isArray(context.JOB_TYPE.settings)) throw new Error("no JOB_TYPE.settings");
try {
  context.compileJob(job);
} catch (err) {
  process.stdout.write(JSON.stringify({ error: String(err) }));
  process.exit(3);
}
process.stdout.write(JSON.stringify({
  settings: context.JOB_TYPE.settings.map((s) => s.key),
  tasks: tasks.map(({ name, type, commands, dependencies }) => ({ name, type, commands, dependencies })),
}));
