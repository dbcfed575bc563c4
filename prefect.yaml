# Prefect deployments of anavi.  In the project folder, with the environment active:
#
#   prefect server start                                   # a local server (SQLite), UI at http://127.0.0.1:4200
#   export PREFECT_API_URL=http://127.0.0.1:4200/api       # in every shell below
#   prefect work-pool create anavi --type process          # once
#   prefect worker start --pool anavi                      # runs the flow runs as local processes
#   prefect deploy --all                                   # the three deployments below
#   prefect deployment run pipeline/anavi                  # or: anavi run-deployment pipeline/anavi
#
# pipeline/anavi runs every stage of dvc.yaml in its order (scenes, poses, rir, labels, views, maps, pretrain,
# train@<model>, recordings, plan, evaluate, report), or those named: -p stages='["pretrain", "train"]'.
# No pull step is given: `prefect deploy` records this folder (its absolute path) as the working directory
# of every run, so the worker runs the code and data of this clone.  The stages' Dask workers report to
# the same API.  On a Dask cluster, give rir (and views) the scheduler's address as an override:
#   prefect deployment run rir/anavi -p overrides='{"task_runner": {"address": "tcp://scheduler:8786"}}'
# (the Dask workers need anavi installed and this folder at the same path, e.g. a shared file system).
name: anavi
prefect-version: 3.9.8

deployments:
  - name: anavi
    description: The DVC pipeline as one flow run, one task per stage (dvc repro <stage>); the stages' runs inside it.
    entrypoint: flows/pipeline.py:pipeline
    tags: [anavi]
    parameters:
      root: "."
    work_pool:
      name: anavi
  - name: anavi
    description: The rir stage (room impulse responses) alone, e.g. on a Dask cluster.
    entrypoint: flows/rir.py:rir
    tags: [anavi]
    work_pool:
      name: anavi
  - name: anavi
    description: The views stage (panoramas) alone, e.g. on a Dask cluster.
    entrypoint: flows/views.py:views
    tags: [anavi]
    work_pool:
      name: anavi
