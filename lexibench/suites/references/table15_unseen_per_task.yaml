name: table15_unseen_per_task
title: "Per-task success rate on the 8 unseen RLBench tasks (LexiconVLA paper, Table 15)"
source: "LexiconVLA paper, tab:sim-unseen; published RLBench numbers, not produced by lexibench"
kind: per_task
unit: percent
notes: "mean and std over three seeds, 25 episodes per task and seed; avg = equal-weight mean of the per-task means, its std is across the three seed-level averages; values printed with one decimal"
split: unseen
tasks:
  - basketball_in_hoop             # Basketball in Hoop
  - close_drawer                   # Close Drawer
  - put_knife_on_chopping_board    # Knife on Board
  - lamp_on                        # Lamp On
  - open_jar                       # Open Jar
  - phone_on_base                  # Phone on Base
  - pick_up_cup                    # Pick up Cup
  - press_switch                   # Press Switch
methods:
  - method: "Act3D"
    backbone: null
    lexicon: false
    note: ""
    avg: [15.7, 2.5]
    tasks:
      basketball_in_hoop:          [1.3, 2.3]
      close_drawer:                [68.0, 4.0]
      put_knife_on_chopping_board: [1.3, 2.3]
      lamp_on:                     [0.0, 0.0]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [0.0, 0.0]
      pick_up_cup:                 [18.7, 4.6]
      press_switch:                [36.0, 10.6]
  - method: "3D Diffuser Actor"
    backbone: null
    lexicon: false
    note: ""
    avg: [28.7, 0.3]
    tasks:
      basketball_in_hoop:          [0.0, 0.0]
      close_drawer:                [94.7, 4.6]
      put_knife_on_chopping_board: [5.3, 2.3]
      lamp_on:                     [0.0, 0.0]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [2.7, 2.3]
      pick_up_cup:                 [42.7, 2.3]
      press_switch:                [84.0, 6.9]
  - method: "SAM2Act"
    backbone: null
    lexicon: false
    note: ""
    avg: [15.5, 1.5]
    tasks:
      basketball_in_hoop:          [0.0, 0.0]
      close_drawer:                [42.7, 2.3]
      put_knife_on_chopping_board: [0.0, 0.0]
      lamp_on:                     [0.0, 0.0]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [1.3, 2.3]
      pick_up_cup:                 [65.3, 10.1]
      press_switch:                [14.7, 8.3]
  - method: "PerAct"
    backbone: peract
    lexicon: false
    note: ""
    avg: [19.0, 1.5]
    tasks:
      basketball_in_hoop:          [0.0, 0.0]
      close_drawer:                [45.3, 8.3]
      put_knife_on_chopping_board: [6.7, 6.1]
      lamp_on:                     [6.7, 6.1]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [0.0, 0.0]
      pick_up_cup:                 [20.0, 4.0]
      press_switch:                [73.3, 8.3]
  - method: "LexiconVLA (PerAct)"
    backbone: peract
    lexicon: true
    note: ""
    avg: [19.3, 0.6]
    tasks:
      basketball_in_hoop:          [0.0, 0.0]
      close_drawer:                [45.3, 9.2]
      put_knife_on_chopping_board: [4.0, 4.0]
      lamp_on:                     [6.7, 4.6]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [0.0, 0.0]
      pick_up_cup:                 [30.7, 4.6]
      press_switch:                [68.0, 6.9]
  - method: "RVT"
    backbone: rvt
    lexicon: false
    note: ""
    avg: [11.8, 2.3]
    tasks:
      basketball_in_hoop:          [0.0, 0.0]
      close_drawer:                [52.0, 8.0]
      put_knife_on_chopping_board: [8.0, 4.0]
      lamp_on:                     [0.0, 0.0]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [0.0, 0.0]
      pick_up_cup:                 [28.0, 4.0]
      press_switch:                [6.7, 4.6]
  - method: "LexiconVLA (RVT)"
    backbone: rvt
    lexicon: true
    note: ""
    avg: [14.5, 1.8]
    tasks:
      basketball_in_hoop:          [0.0, 0.0]
      close_drawer:                [49.3, 6.1]
      put_knife_on_chopping_board: [5.3, 4.6]
      lamp_on:                     [0.0, 0.0]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [0.0, 0.0]
      pick_up_cup:                 [33.3, 12.2]
      press_switch:                [28.0, 4.0]
  - method: "RVT-2"
    backbone: rvt2
    lexicon: false
    note: ""
    avg: [18.0, 0.5]
    tasks:
      basketball_in_hoop:          [0.0, 0.0]
      close_drawer:                [64.0, 4.0]
      put_knife_on_chopping_board: [4.0, 0.0]
      lamp_on:                     [1.3, 2.3]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [6.7, 8.3]
      pick_up_cup:                 [42.7, 6.1]
      press_switch:                [25.3, 4.6]
  - method: "LexiconVLA (RVT-2)"
    backbone: rvt2
    lexicon: true
    note: ""
    avg: [19.8, 0.8]
    tasks:
      basketball_in_hoop:          [1.3, 2.3]
      close_drawer:                [73.3, 2.3]
      put_knife_on_chopping_board: [4.0, 4.0]
      lamp_on:                     [0.0, 0.0]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [1.3, 2.3]
      pick_up_cup:                 [62.7, 10.1]
      press_switch:                [16.0, 6.9]
  - method: "BridgeVLA++"
    backbone: bridgevla_pp
    lexicon: false
    note: "* results obtained by repeatedly fine-tuning and evaluating from the officially released pre-trained checkpoint"
    avg: [19.2, 2.0]
    tasks:
      basketball_in_hoop:          [0.0, 0.0]
      close_drawer:                [70.7, 10.1]
      put_knife_on_chopping_board: [5.3, 6.1]
      lamp_on:                     [0.0, 0.0]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [2.7, 4.6]
      pick_up_cup:                 [54.7, 8.3]
      press_switch:                [20.0, 6.9]
  - method: "LexiconVLA (BridgeVLA++)"
    backbone: bridgevla_pp
    lexicon: true
    note: ""
    avg: [26.8, 1.2]
    tasks:
      basketball_in_hoop:          [22.7, 12.2]
      close_drawer:                [84.0, 0.0]
      put_knife_on_chopping_board: [6.7, 2.3]
      lamp_on:                     [0.0, 0.0]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [9.3, 2.3]
      pick_up_cup:                 [62.7, 12.2]
      press_switch:                [29.3, 8.3]
  - method: "BridgeVLA"
    backbone: bridgevla
    lexicon: false
    note: ""
    avg: [16.7, 1.3]
    tasks:
      basketball_in_hoop:          [9.3, 4.6]
      close_drawer:                [44.0, 0.0]
      put_knife_on_chopping_board: [4.0, 0.0]
      lamp_on:                     [2.7, 2.3]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [4.0, 4.0]
      pick_up_cup:                 [57.3, 12.9]
      press_switch:                [12.0, 4.0]
  - method: "LexiconVLA (BridgeVLA)"
    backbone: bridgevla
    lexicon: true
    note: ""
    avg: [34.2, 2.0]
    tasks:
      basketball_in_hoop:          [36.0, 6.9]
      close_drawer:                [61.3, 2.3]
      put_knife_on_chopping_board: [8.0, 4.0]
      lamp_on:                     [56.0, 0.0]
      open_jar:                    [0.0, 0.0]
      phone_on_base:               [24.0, 8.0]
      pick_up_cup:                 [82.7, 8.3]
      press_switch:                [5.3, 2.3]
