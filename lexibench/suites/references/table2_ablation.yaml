name: table2_ablation
title: "Ablation study of LexiconVLA with BridgeVLA as base policy (LexiconVLA paper, Table 2)"
source: "LexiconVLA paper, tab:module_ablation; published RLBench numbers, not produced by lexibench"
kind: ablation
unit: percent
notes: "means only (the paper gives no std for this table); all arms use BridgeVLA as the base policy"
methods:
  - method: "LexiconVLA (BridgeVLA)"
    arm: full
    backbone: bridgevla
    lexicon: true
    note: ""
    groups: {unseen: [34.17, null], seen: [87.48, null], overall: [71.08, null]}
  - method: "LexiconVLA (BridgeVLA) w/o Planner"
    arm: no_planner
    backbone: bridgevla
    lexicon: true
    note: ""
    groups: {unseen: [28.50, null], seen: [88.22, null], overall: [69.85, null]}
  - method: "LexiconVLA (BridgeVLA) w/o Codebooks"
    arm: no_codebooks
    backbone: bridgevla
    lexicon: true
    note: ""
    groups: {unseen: [26.00, null], seen: [87.78, null], overall: [68.77, null]}
  - method: "LexiconVLA (BridgeVLA) w/o Global Codebook"
    arm: no_global_codebook
    backbone: bridgevla
    lexicon: true
    note: ""
    groups: {unseen: [26.50, null], seen: [85.33, null], overall: [67.23, null]}
  - method: "LexiconVLA (BridgeVLA) w/o Detail Codebook"
    arm: no_detail_codebook
    backbone: bridgevla
    lexicon: true
    note: ""
    groups: {unseen: [29.50, null], seen: [87.11, null], overall: [69.38, null]}
  - method: "LexiconVLA (BridgeVLA) w/o V3A"
    arm: no_v3a
    backbone: bridgevla
    lexicon: true
    note: ""
    groups: {unseen: [26.50, null], seen: [84.89, null], overall: [66.92, null]}
