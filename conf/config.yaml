# gaitexp: one job = dataset -> segmentation -> estimator -> smoother -> controller -> plant -> metrics
defaults:
  - base_config
  - dataset: synthetic
  - segmentation: events
  - estimator: piecewise_sigmoid
  - smoother: kalman
  - controller: virtual_constraint
  - plant: none
  - evaluation: in_sample
  - tracking: mlflow
  # trigger settings by use: offline (the segmentation's defaults) | realtime (+experiment=realtime);
  # conf/trigger_settings/<segmentation>_<preset>.yaml, where it exists, is merged into the segmentation
  - trigger_preset: offline
  - optional trigger_settings@segmentation: ${segmentation}_${trigger_preset}
  # Hydra's basic sweeper, its up-front check of every job run on the joblib workers
  # (hydra/sweeper=basic: the same check in the driver, one job after another)
  - override hydra/sweeper: parallel_check
  - _self_

seed: 0
name: gaitexp
# one switch for estimator/smoother/controller.model_by: mode (per-mode fits picked by the
# true label, the oracle) | global (one fit, no labels) | null (each component's own setting)
model_by: null

hydra:
  # no .hydra/ folder per job (Hydra's config.yaml, hydra.yaml, overrides.yaml: ~14 ms of YAML
  # a job): the job folder has gaitexp's config.yaml (resolved) and gaitexp_job.json (its
  # overrides); hydra.output_subdir=.hydra brings Hydra's folder back
  output_subdir: null
  job:
    chdir: false
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
    subdir: ${hydra.job.num}
  callbacks:
    mlflow_sweep:
      _target_: gaitexp.tracking.callbacks.MlflowSweepCallback
  help:
    app_name: gaitexp
    template: |-
      gaitexp: gait-phase estimation experiments (Chen et al. 2022 reproduced and extended).

      One job = dataset -> segmentation -> estimator -> smoother -> controller -> plant -> metrics.
      Outputs land in the job's folder (traces.parquet, metrics.parquet, figures) and in MLflow
      (sqlite:///outputs/mlflow.db by default; browse with the README's `mlflow ui` command).

      Config groups (pick one entry per group, e.g. estimator=atan2_int):
      ${gaitexp_groups:}

      Examples:
        gaitexp                                          # paper method on the synthetic default
        gaitexp dataset=tidy dataset.root=../shared/data/real
        gaitexp -m estimator.retraction=true,false hydra/launcher=joblib

      Show the composed config: gaitexp --cfg job      Override anything: key=value
