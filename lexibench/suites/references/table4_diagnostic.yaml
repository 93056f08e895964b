name: table4_diagnostic
title: "Diagnostic probe: full-task vs. isolated atomic-action success (LexiconVLA paper, Table 4)"
source: "LexiconVLA paper, tab:diagnostic; published RLBench numbers, not produced by lexibench"
kind: diagnostic
unit: percent
notes: "full = full-task SR (RLBench success detection), atomic = atomic SR pooled over valid segments of the task; ten validation demonstrations per task"
tasks:
  - reach_and_drag                 # Reach & drag
  - place_wine_at_rack_location    # Place wine
  - sweep_to_dustpan_of_size       # Sweep to dustpan
  - slide_block_to_color_target    # Slide block
  - close_jar                      # Close jar
  - push_buttons                   # Push buttons
  - open_drawer                    # Open drawer
methods:
  - method: "PerAct"
    backbone: peract
    lexicon: false
    note: ""
    tasks:
      reach_and_drag:              {full: 100.0, atomic: 18.0}
      place_wine_at_rack_location: {full: 50.0, atomic: 29.7}
      sweep_to_dustpan_of_size:    {full: 70.0, atomic: 0.0}
      slide_block_to_color_target: {full: 100.0, atomic: 16.0}
      close_jar:                   {full: 40.0, atomic: 14.0}
      push_buttons:                {full: 20.0, atomic: 40.0}
      open_drawer:                 {full: 80.0, atomic: 81.5}
  - method: "BridgeVLA++"
    backbone: bridgevla_pp
    lexicon: false
    note: ""
    tasks:
      reach_and_drag:              {full: 80.0, atomic: 26.0}
      place_wine_at_rack_location: {full: 90.0, atomic: 33.3}
      sweep_to_dustpan_of_size:    {full: 100.0, atomic: 40.0}
      slide_block_to_color_target: {full: 100.0, atomic: 31.4}
      close_jar:                   {full: 100.0, atomic: 25.0}
      push_buttons:                {full: 100.0, atomic: 56.7}
      open_drawer:                 {full: 100.0, atomic: 60.0}
  - method: "Act3D"
    backbone: null
    lexicon: false
    note: ""
    tasks:
      reach_and_drag:              {full: 90.0, atomic: 22.0}
      place_wine_at_rack_location: {full: 80.0, atomic: 26.3}
      sweep_to_dustpan_of_size:    {full: 100.0, atomic: 17.5}
      slide_block_to_color_target: {full: 80.0, atomic: 26.0}
      close_jar:                   {full: 90.0, atomic: 24.0}
      push_buttons:                {full: 100.0, atomic: 50.0}
      open_drawer:                 {full: 90.0, atomic: 65.5}
  - method: "RVT-2"
    backbone: rvt2
    lexicon: false
    note: ""
    tasks:
      reach_and_drag:              {full: 90.0, atomic: 36.0}
      place_wine_at_rack_location: {full: 80.0, atomic: 45.0}
      sweep_to_dustpan_of_size:    {full: 100.0, atomic: 17.5}
      slide_block_to_color_target: {full: 70.0, atomic: 14.0}
      close_jar:                   {full: 20.0, atomic: 20.0}
      push_buttons:                {full: 100.0, atomic: 40.0}
      open_drawer:                 {full: 90.0, atomic: 76.7}
  - method: "3DDA"
    backbone: null
    lexicon: false
    note: "3D Diffuser Actor"
    tasks:
      reach_and_drag:              {full: 100.0, atomic: 22.0}
      place_wine_at_rack_location: {full: 80.0, atomic: 25.6}
      sweep_to_dustpan_of_size:    {full: 80.0, atomic: 25.0}
      slide_block_to_color_target: {full: 90.0, atomic: 22.0}
      close_jar:                   {full: 60.0, atomic: 0.0}
      push_buttons:                {full: 100.0, atomic: 66.7}
      open_drawer:                 {full: 100.0, atomic: 64.3}
  - method: "LexiconVLA"
    backbone: null
    lexicon: true
    note: "base policy not stated in the table"
    tasks:
      reach_and_drag:              {full: 100.0, atomic: 58.0}
      place_wine_at_rack_location: {full: 70.0, atomic: 69.2}
      sweep_to_dustpan_of_size:    {full: 100.0, atomic: 35.0}
      slide_block_to_color_target: {full: 100.0, atomic: 66.0}
      close_jar:                   {full: 100.0, atomic: 67.5}
      push_buttons:                {full: 100.0, atomic: 83.3}
      open_drawer:                 {full: 100.0, atomic: 83.3}
