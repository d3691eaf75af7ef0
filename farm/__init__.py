"""Past one machine: grasp trials and scene ranges as Ray tasks, and job templates for render farms.

* ``python -m bingrasp.farm run sim ...`` and ``run scenes ...`` (cli.py) drive a Ray
  cluster: a local one started for the run (``--address local``, the default), the
  cluster this machine belongs to (``auto``) or one named by ``HOST:PORT``.
* ``python -m bingrasp.farm chunk --range A-B --out DS -- <generate.py options>`` renders one
  range of scene indices in fresh processes: the command the Open Job Description and
  Flamenco templates (``templates/``) and SLURM arrays run.

Ray is an optional extra (``pip install 'bingrasp[farm]'``); nothing here imports bpy:
scenes are rendered by ``headless/generate.py`` subprocesses.
"""
