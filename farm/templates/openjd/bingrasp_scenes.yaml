# Open Job Description (the job format of AWS Deadline Cloud): a bingrasp dataset rendered in ranges of scenes.
# Each task gets one contiguous range of scene indices (Task.Param.Scenes, e.g. "4-7") and renders it with
# `python -m bingrasp.farm chunk` (fresh bpy processes); the last step runs the plain command over the whole
# range, which skips every complete scene and writes dataset.json and index.sqlite as one machine would.
# Locally:  openjd run farm/templates/openjd/bingrasp_scenes.yaml --step Finish --run-dependencies \
#             -p Library=LIB -p Out=DS -p SceneRange=0-11 -p ChunkSize=4 -p Seed=0 -p Python=.venv/bin/python
specificationVersion: jobtemplate-2023-09
extensions:
  - TASK_CHUNKING
name: bingrasp scenes {{Param.SceneRange}}
parameterDefinitions:
  - name: Library
    type: PATH
    objectType: DIRECTORY
    dataFlow: IN
    description: The grasp library folder (python -m bingrasp.sim run ... --out LIB).
  - name: Out
    type: PATH
    objectType: DIRECTORY
    dataFlow: OUT
    description: The dataset folder (storage every worker sees).
  - name: SceneRange
    type: STRING
    default: "0-11"
    description: Scene indices FIRST-LAST, both included (the dataset holds FIRST..LAST).
  - name: ChunkSize
    type: INT
    default: 4
    minValue: 1
    description: Scenes per task.
  - name: RecycleAfter
    type: INT
    default: 4
    minValue: 1
    description: A fresh bpy process after this many scenes.
  - name: Seed
    type: INT
    default: 0
    minValue: 0
  - name: RenderPreset
    type: STRING
    default: quick
    allowedValues: [quick, final, eevee, preview, labels]
  - name: Python
    type: STRING
    default: python
    description: An interpreter with bingrasp and bpy 5.0.1 installed (e.g. the repository's .venv/bin/python).
steps:
  - name: Render
    parameterSpace:
      taskParameterDefinitions:
        - name: Scenes
          type: CHUNK[INT]
          range: "{{Param.SceneRange}}"
          chunks:
            defaultTaskCount: "{{Param.ChunkSize}}"
            rangeConstraint: CONTIGUOUS
    script:
      actions:
        onRun:
          command: "{{Param.Python}}"
          args:
            - "-m"
            - "bingrasp.farm"
            - "chunk"
            - "--range"
            - "{{Task.Param.Scenes}}"
            - "--recycle-after"
            - "{{Param.RecycleAfter}}"
            - "--out"
            - "{{Param.Out}}"
            - "--"
            - "--library"
            - "{{Param.Library}}"
            - "--seed"
            - "{{Param.Seed}}"
            - "--preset"
            - "{{Param.RenderPreset}}"
  - name: Finish
    dependencies:
      - dependsOn: Render
    script:
      actions:
        onRun:
          command: "{{Param.Python}}"
          args:
            - "-m"
            - "bingrasp.farm"
            - "chunk"
            - "--range"
            - "{{Param.SceneRange}}"
            - "--out"
            - "{{Param.Out}}"
            - "--"
            - "--library"
            - "{{Param.Library}}"
            - "--seed"
            - "{{Param.Seed}}"
            - "--preset"
            - "{{Param.RenderPreset}}"
