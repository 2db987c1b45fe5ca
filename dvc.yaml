# The stability study (Chapters 2-3) as a DVC pipeline. Every stage calls the trunkdyn
# command line; `dvc repro` runs what is out of date, `dvc dag` draws the graph.
stages:
  synth:
    # SYNTHETIC cohort: 10 subjects x 16 trials in the sensor-export format (Appendix B).
    cmd: trunkdyn synth --out data/synthetic --params params.yaml
    deps:
      - lib/trunkdyn/synth
      - lib/trunkdyn/io/sensor_export.py
    params:
      - cohort.subjects
      - synth
    outs:
      - data/synthetic

  trials:
    # One stage per subject x condition; each caches its two replicates' results.
    matrix:
      subject: ${cohort.subjects}
      condition: ${cohort.conditions}
    cmd: >-
      trunkdyn trials --raw data/synthetic --subject ${item.subject}
      --condition ${item.condition} --out results/trials --params params.yaml
    deps:
      - data/synthetic/${item.subject}/${item.condition}_r1.exp
      - data/synthetic/${item.subject}/${item.condition}_r2.exp
      - lib/trunkdyn/io
      - lib/trunkdyn/kinematics.py
      - lib/trunkdyn/stability
      - lib/trunkdyn/pipeline.py
    params:
      - preprocess
      - stability
    outs:
      - results/trials/${item.subject}/${item.condition}_r1.nc
      - results/trials/${item.subject}/${item.condition}_r2.nc

  aggregate:
    cmd: trunkdyn aggregate --trials results/trials --out results/stability.nc --params params.yaml
    deps:
      - results/trials
      - lib/trunkdyn/pipeline.py
    params:
      - cohort
    outs:
      - results/stability.nc

  stats_synthetic:
    cmd: trunkdyn stats results/stability.nc --out results/stats/synthetic.json
    deps:
      - results/stability.nc
      - lib/trunkdyn/stats.py
      - lib/trunkdyn/pipeline.py
    outs:
      - results/stats/synthetic.json

  stats_published:
    # Table 3.2 from the published per-trial table (Appendix C).
    cmd: trunkdyn stats data/published/appendix_c_lambda.csv --out results/stats/published.json
    deps:
      - data/published/appendix_c_lambda.csv
      - lib/trunkdyn/stats.py
      - lib/trunkdyn/pipeline.py
    outs:
      - results/stats/published.json

  notebook_02:
    cmd: >-
      trunkdyn notebook notebooks/02_stability_background.ipynb
      --out results/notebooks/02_stability_background.ipynb
      --html results/html/02_stability_background.html
    deps:
      - notebooks/02_stability_background.ipynb
      - lib/trunkdyn/stability
      - lib/trunkdyn/notebook.py
    outs:
      - results/notebooks/02_stability_background.ipynb
      - results/html/02_stability_background.html

  notebook_03:
    cmd: >-
      trunkdyn notebook notebooks/03_fatigue_stability.ipynb
      --out results/notebooks/03_fatigue_stability.ipynb
      --html results/html/03_fatigue_stability.html
    deps:
      - notebooks/03_fatigue_stability.ipynb
      - lib/trunkdyn/notebook.py
      - lib/trunkdyn/io
      - lib/trunkdyn/kinematics.py
      - lib/trunkdyn/stability
      - lib/trunkdyn/stats.py
      - lib/trunkdyn/pipeline.py
      - data/published
      - data/synthetic/S01/before_symmetric_constrained_r1.exp
      - results/stability.nc
      - results/stats/synthetic.json
      - results/stats/published.json
    params:
      - preprocess
      - stability
    outs:
      - results/notebooks/03_fatigue_stability.ipynb
      - results/html/03_fatigue_stability.html
