name: table1_main
title: "Multi-task performance on RLBench (LexiconVLA paper, Table 1)"
source: "LexiconVLA paper, tab:success_rates; published RLBench numbers, not produced by lexibench"
kind: main
unit: percent
notes: "mean and std over three seeds, 25 episodes per task and seed; groups: unseen = 8 policy-unseen tasks, seen = 18 seen tasks, overall = all 26"
methods:
  - method: "Act3D"
    backbone: null
    lexicon: false
    note: ""
    groups: {unseen: [15.67, 2.52], seen: [65.19, 1.22], overall: [49.95, 1.43]}
  - method: "3D Diffuser Actor"
    backbone: null
    lexicon: false
    note: ""
    groups: {unseen: [28.67, 0.29], seen: [78.30, 1.92], overall: [63.03, 1.34]}
  - method: "SAM2Act"
    backbone: null
    lexicon: false
    note: ""
    groups: {unseen: [15.50, 1.50], seen: [84.30, 1.80], overall: [63.13, 1.02]}
  - method: "PerAct"
    backbone: peract
    lexicon: false
    note: ""
    groups: {unseen: [19.00, 1.50], seen: [37.11, 2.12], overall: [31.54, 1.34]}
  - method: "LexiconVLA (PerAct)"
    backbone: peract
    lexicon: true
    note: ""
    groups: {unseen: [19.33, 0.58], seen: [39.48, 2.11], overall: [33.28, 1.62]}
  - method: "RVT"
    backbone: rvt
    lexicon: false
    note: ""
    groups: {unseen: [11.83, 2.31], seen: [59.33, 2.04], overall: [44.72, 2.00]}
  - method: "LexiconVLA (RVT)"
    backbone: rvt
    lexicon: true
    note: ""
    groups: {unseen: [14.50, 1.80], seen: [60.81, 1.14], overall: [46.56, 0.99]}
  - method: "RVT-2"
    backbone: rvt2
    lexicon: false
    note: ""
    groups: {unseen: [18.00, 0.50], seen: [75.63, 1.00], overall: [57.90, 0.64]}
  - method: "LexiconVLA (RVT-2)"
    backbone: rvt2
    lexicon: true
    note: ""
    groups: {unseen: [19.83, 0.76], seen: [76.30, 0.34], overall: [58.92, 0.31]}
  - method: "BridgeVLA++"
    backbone: bridgevla_pp
    lexicon: false
    note: "* results obtained by repeatedly fine-tuning and evaluating from the officially released pre-trained checkpoint"
    groups: {unseen: [19.17, 2.02], seen: [79.70, 1.12], overall: [61.08, 1.20]}
  - method: "LexiconVLA (BridgeVLA++)"
    backbone: bridgevla_pp
    lexicon: true
    note: ""
    groups: {unseen: [26.83, 1.15], seen: [77.04, 1.68], overall: [61.59, 0.99]}
  - method: "BridgeVLA"
    backbone: bridgevla
    lexicon: false
    note: ""
    groups: {unseen: [16.67, 1.26], seen: [89.78, 1.02], overall: [67.28, 0.94]}
  - method: "LexiconVLA (BridgeVLA)"
    backbone: bridgevla
    lexicon: true
    note: ""
    groups: {unseen: [34.17, 2.02], seen: [87.48, 0.93], overall: [71.08, 1.16]}
