format: jb-book
root: intro
parts:
  - caption: The method
    chapters:
      - file: notebooks/01_model
      - file: notebooks/02_cost
      - file: notebooks/03_dmp_bbo
      - file: notebooks/04_physics
  - caption: The experiments
    chapters:
      - file: notebooks/11_calibration
      - file: notebooks/05_table1
      - file: notebooks/06_friction
      - file: notebooks/07_stability
      - file: notebooks/08_success_maps
      - file: notebooks/09_sensitivity
      - file: notebooks/10_reality_gap
      - file: notebooks/12_baselines
      - file: notebooks/13_terminal
      - file: notebooks/14_drake
      - file: findings
      - file: performance
  - caption: Using mcexp
    chapters:
      - file: usage
      - file: library
      - file: reproduce
      - file: add_task
