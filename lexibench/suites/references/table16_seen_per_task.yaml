name: table16_seen_per_task
title: "Per-task success rate on the 18 seen RLBench tasks (LexiconVLA paper, Table 16)"
source: "LexiconVLA paper, tab:sim-seen; published RLBench numbers, not produced by lexibench"
kind: per_task
unit: percent
notes: "mean and std over three seeds, 25 episodes per task and seed; avg = equal-weight mean of the per-task means, its std is across the three seed-level averages; values printed with one decimal"
split: seen
tasks:
  - close_jar                      # Close Jar
  - reach_and_drag                 # Drag Stick
  - insert_onto_square_peg         # Insert Peg
  - meat_off_grill                 # Meat off Grill
  - open_drawer                    # Open Drawer
  - place_cups                     # Place Cups
  - place_wine_at_rack_location    # Place Wine
  - push_buttons                   # Push Buttons
  - put_groceries_in_cupboard      # Put in Cupboard
  - put_item_in_drawer             # Put in Drawer
  - put_money_in_safe              # Put in Safe
  - light_bulb_in                  # Screw Bulb
  - slide_block_to_color_target    # Slide Block
  - place_shape_in_shape_sorter    # Sort Shape
  - stack_blocks                   # Stack Blocks
  - stack_cups                     # Stack Cups
  - sweep_to_dustpan_of_size       # Sweep to Dustpan
  - turn_tap                       # Turn Tap
methods:
  - method: "Act3D"
    backbone: null
    lexicon: false
    note: ""
    avg: [65.2, 1.2]
    tasks:
      close_jar:                   [100.0, 0.0]
      reach_and_drag:              [66.7, 8.3]
      insert_onto_square_peg:      [13.3, 2.3]
      meat_off_grill:              [100.0, 0.0]
      open_drawer:                 [90.7, 9.2]
      place_cups:                  [8.0, 4.0]
      place_wine_at_rack_location: [65.3, 4.6]
      push_buttons:                [100.0, 0.0]
      put_groceries_in_cupboard:   [65.3, 6.1]
      put_item_in_drawer:          [76.0, 4.0]
      put_money_in_safe:           [100.0, 0.0]
      light_bulb_in:               [41.3, 12.9]
      slide_block_to_color_target: [96.0, 0.0]
      place_shape_in_shape_sorter: [45.3, 2.3]
      stack_blocks:                [5.3, 6.1]
      stack_cups:                  [12.0, 6.9]
      sweep_to_dustpan_of_size:    [93.3, 6.1]
      turn_tap:                    [94.7, 6.1]
  - method: "3D Diffuser Actor"
    backbone: null
    lexicon: false
    note: ""
    avg: [78.3, 1.9]
    tasks:
      close_jar:                   [96.0, 0.0]
      reach_and_drag:              [98.7, 2.3]
      insert_onto_square_peg:      [60.0, 8.0]
      meat_off_grill:              [100.0, 0.0]
      open_drawer:                 [77.3, 12.2]
      place_cups:                  [33.3, 6.1]
      place_wine_at_rack_location: [90.7, 6.1]
      push_buttons:                [100.0, 0.0]
      put_groceries_in_cupboard:   [81.3, 6.1]
      put_item_in_drawer:          [88.0, 0.0]
      put_money_in_safe:           [94.7, 2.3]
      light_bulb_in:               [82.7, 2.3]
      slide_block_to_color_target: [100.0, 0.0]
      place_shape_in_shape_sorter: [12.0, 8.0]
      stack_blocks:                [84.0, 4.0]
      stack_cups:                  [40.0, 4.0]
      sweep_to_dustpan_of_size:    [72.0, 4.0]
      turn_tap:                    [98.7, 2.3]
  - method: "SAM2Act"
    backbone: null
    lexicon: false
    note: ""
    avg: [84.3, 1.8]
    tasks:
      close_jar:                   [100.0, 0.0]
      reach_and_drag:              [100.0, 0.0]
      insert_onto_square_peg:      [80.0, 0.0]
      meat_off_grill:              [100.0, 0.0]
      open_drawer:                 [90.7, 4.6]
      place_cups:                  [33.3, 4.6]
      place_wine_at_rack_location: [96.0, 0.0]
      push_buttons:                [100.0, 0.0]
      put_groceries_in_cupboard:   [65.3, 8.3]
      put_item_in_drawer:          [97.3, 4.6]
      put_money_in_safe:           [98.7, 2.3]
      light_bulb_in:               [94.7, 2.3]
      slide_block_to_color_target: [76.0, 4.0]
      place_shape_in_shape_sorter: [42.7, 8.3]
      stack_blocks:                [73.3, 4.6]
      stack_cups:                  [77.3, 10.1]
      sweep_to_dustpan_of_size:    [98.7, 2.3]
      turn_tap:                    [93.3, 2.3]
  - method: "PerAct"
    backbone: peract
    lexicon: false
    note: ""
    avg: [37.1, 2.1]
    tasks:
      close_jar:                   [34.7, 4.6]
      reach_and_drag:              [90.7, 2.3]
      insert_onto_square_peg:      [0.0, 0.0]
      meat_off_grill:              [88.0, 4.0]
      open_drawer:                 [81.3, 8.3]
      place_cups:                  [0.0, 0.0]
      place_wine_at_rack_location: [50.7, 15.1]
      push_buttons:                [26.7, 2.3]
      put_groceries_in_cupboard:   [6.7, 2.3]
      put_item_in_drawer:          [21.3, 2.3]
      put_money_in_safe:           [34.7, 10.1]
      light_bulb_in:               [8.0, 0.0]
      slide_block_to_color_target: [57.3, 10.1]
      place_shape_in_shape_sorter: [0.0, 0.0]
      stack_blocks:                [17.3, 2.3]
      stack_cups:                  [5.3, 2.3]
      sweep_to_dustpan_of_size:    [58.7, 6.1]
      turn_tap:                    [86.7, 6.1]
  - method: "LexiconVLA (PerAct)"
    backbone: peract
    lexicon: true
    note: ""
    avg: [39.5, 2.1]
    tasks:
      close_jar:                   [9.3, 2.3]
      reach_and_drag:              [81.3, 4.6]
      insert_onto_square_peg:      [4.0, 4.0]
      meat_off_grill:              [78.7, 2.3]
      open_drawer:                 [76.0, 10.6]
      place_cups:                  [0.0, 0.0]
      place_wine_at_rack_location: [50.7, 2.3]
      push_buttons:                [37.3, 2.3]
      put_groceries_in_cupboard:   [17.3, 6.1]
      put_item_in_drawer:          [58.7, 8.3]
      put_money_in_safe:           [40.0, 6.9]
      light_bulb_in:               [22.7, 8.3]
      slide_block_to_color_target: [61.3, 6.1]
      place_shape_in_shape_sorter: [1.3, 2.3]
      stack_blocks:                [17.3, 6.1]
      stack_cups:                  [1.3, 2.3]
      sweep_to_dustpan_of_size:    [62.7, 2.3]
      turn_tap:                    [90.7, 6.1]
  - method: "RVT"
    backbone: rvt
    lexicon: false
    note: ""
    avg: [59.3, 2.0]
    tasks:
      close_jar:                   [36.0, 4.0]
      reach_and_drag:              [92.0, 0.0]
      insert_onto_square_peg:      [26.7, 8.3]
      meat_off_grill:              [97.3, 2.3]
      open_drawer:                 [77.3, 6.1]
      place_cups:                  [1.3, 2.3]
      place_wine_at_rack_location: [92.0, 4.0]
      push_buttons:                [100.0, 0.0]
      put_groceries_in_cupboard:   [36.0, 8.0]
      put_item_in_drawer:          [86.7, 11.5]
      put_money_in_safe:           [65.3, 4.6]
      light_bulb_in:               [48.0, 6.9]
      slide_block_to_color_target: [78.7, 6.1]
      place_shape_in_shape_sorter: [33.3, 4.6]
      stack_blocks:                [37.3, 9.2]
      stack_cups:                  [9.3, 4.6]
      sweep_to_dustpan_of_size:    [58.7, 6.1]
      turn_tap:                    [92.0, 0.0]
  - method: "LexiconVLA (RVT)"
    backbone: rvt
    lexicon: true
    note: ""
    avg: [60.8, 1.1]
    tasks:
      close_jar:                   [28.0, 4.0]
      reach_and_drag:              [94.7, 2.3]
      insert_onto_square_peg:      [13.3, 2.3]
      meat_off_grill:              [93.3, 2.3]
      open_drawer:                 [82.7, 4.6]
      place_cups:                  [1.3, 2.3]
      place_wine_at_rack_location: [88.0, 6.9]
      push_buttons:                [100.0, 0.0]
      put_groceries_in_cupboard:   [56.0, 8.0]
      put_item_in_drawer:          [85.3, 2.3]
      put_money_in_safe:           [64.0, 4.0]
      light_bulb_in:               [49.3, 6.1]
      slide_block_to_color_target: [85.3, 4.6]
      place_shape_in_shape_sorter: [33.3, 6.1]
      stack_blocks:                [33.3, 2.3]
      stack_cups:                  [22.7, 4.6]
      sweep_to_dustpan_of_size:    [74.7, 6.1]
      turn_tap:                    [89.3, 2.3]
  - method: "RVT-2"
    backbone: rvt2
    lexicon: false
    note: ""
    avg: [75.6, 1.0]
    tasks:
      close_jar:                   [18.7, 6.1]
      reach_and_drag:              [98.7, 2.3]
      insert_onto_square_peg:      [26.7, 6.1]
      meat_off_grill:              [100.0, 0.0]
      open_drawer:                 [85.3, 6.1]
      place_cups:                  [50.7, 6.1]
      place_wine_at_rack_location: [92.0, 8.0]
      push_buttons:                [96.0, 0.0]
      put_groceries_in_cupboard:   [57.3, 2.3]
      put_item_in_drawer:          [93.3, 6.1]
      put_money_in_safe:           [100.0, 0.0]
      light_bulb_in:               [97.3, 2.3]
      slide_block_to_color_target: [70.7, 6.1]
      place_shape_in_shape_sorter: [46.7, 4.6]
      stack_blocks:                [76.0, 4.0]
      stack_cups:                  [61.3, 4.6]
      sweep_to_dustpan_of_size:    [96.0, 0.0]
      turn_tap:                    [94.7, 2.3]
  - method: "LexiconVLA (RVT-2)"
    backbone: rvt2
    lexicon: true
    note: ""
    avg: [76.3, 0.3]
    tasks:
      close_jar:                   [24.0, 4.0]
      reach_and_drag:              [94.7, 2.3]
      insert_onto_square_peg:      [44.0, 4.0]
      meat_off_grill:              [100.0, 0.0]
      open_drawer:                 [88.0, 6.9]
      place_cups:                  [38.7, 6.1]
      place_wine_at_rack_location: [93.3, 4.6]
      push_buttons:                [96.0, 0.0]
      put_groceries_in_cupboard:   [54.7, 6.1]
      put_item_in_drawer:          [98.7, 2.3]
      put_money_in_safe:           [98.7, 2.3]
      light_bulb_in:               [94.7, 4.6]
      slide_block_to_color_target: [72.0, 6.9]
      place_shape_in_shape_sorter: [42.7, 4.6]
      stack_blocks:                [73.3, 6.1]
      stack_cups:                  [72.0, 4.0]
      sweep_to_dustpan_of_size:    [100.0, 0.0]
      turn_tap:                    [88.0, 4.0]
  - method: "BridgeVLA++"
    backbone: bridgevla_pp
    lexicon: false
    note: "* results obtained by repeatedly fine-tuning and evaluating from the officially released pre-trained checkpoint"
    avg: [79.7, 1.1]
    tasks:
      close_jar:                   [100.0, 0.0]
      reach_and_drag:              [44.0, 6.9]
      insert_onto_square_peg:      [34.7, 10.1]
      meat_off_grill:              [100.0, 0.0]
      open_drawer:                 [96.0, 4.0]
      place_cups:                  [56.0, 4.0]
      place_wine_at_rack_location: [97.3, 4.6]
      push_buttons:                [100.0, 0.0]
      put_groceries_in_cupboard:   [81.3, 8.3]
      put_item_in_drawer:          [93.3, 4.6]
      put_money_in_safe:           [96.0, 4.0]
      light_bulb_in:               [85.3, 2.3]
      slide_block_to_color_target: [94.7, 6.1]
      place_shape_in_shape_sorter: [58.7, 4.6]
      stack_blocks:                [68.0, 6.9]
      stack_cups:                  [37.3, 11.5]
      sweep_to_dustpan_of_size:    [98.7, 2.3]
      turn_tap:                    [93.3, 2.3]
  - method: "LexiconVLA (BridgeVLA++)"
    backbone: bridgevla_pp
    lexicon: true
    note: ""
    avg: [77.0, 1.7]
    tasks:
      close_jar:                   [92.0, 0.0]
      reach_and_drag:              [58.7, 4.6]
      insert_onto_square_peg:      [36.0, 8.0]
      meat_off_grill:              [98.7, 2.3]
      open_drawer:                 [97.3, 2.3]
      place_cups:                  [44.0, 4.0]
      place_wine_at_rack_location: [97.3, 2.3]
      push_buttons:                [100.0, 0.0]
      put_groceries_in_cupboard:   [76.0, 0.0]
      put_item_in_drawer:          [96.0, 0.0]
      put_money_in_safe:           [97.3, 2.3]
      light_bulb_in:               [80.0, 4.0]
      slide_block_to_color_target: [100.0, 0.0]
      place_shape_in_shape_sorter: [61.3, 6.1]
      stack_blocks:                [70.7, 6.1]
      stack_cups:                  [12.0, 6.9]
      sweep_to_dustpan_of_size:    [76.0, 4.0]
      turn_tap:                    [93.3, 4.6]
  - method: "BridgeVLA"
    backbone: bridgevla
    lexicon: false
    note: ""
    avg: [89.8, 1.0]
    tasks:
      close_jar:                   [100.0, 0.0]
      reach_and_drag:              [100.0, 0.0]
      insert_onto_square_peg:      [98.7, 2.3]
      meat_off_grill:              [100.0, 0.0]
      open_drawer:                 [96.0, 0.0]
      place_cups:                  [45.3, 4.6]
      place_wine_at_rack_location: [90.7, 6.1]
      push_buttons:                [100.0, 0.0]
      put_groceries_in_cupboard:   [84.0, 4.0]
      put_item_in_drawer:          [97.3, 2.3]
      put_money_in_safe:           [98.7, 2.3]
      light_bulb_in:               [97.3, 2.3]
      slide_block_to_color_target: [97.3, 4.6]
      place_shape_in_shape_sorter: [70.7, 2.3]
      stack_blocks:                [77.3, 8.3]
      stack_cups:                  [70.7, 8.3]
      sweep_to_dustpan_of_size:    [100.0, 0.0]
      turn_tap:                    [92.0, 0.0]
  - method: "LexiconVLA (BridgeVLA)"
    backbone: bridgevla
    lexicon: true
    note: ""
    avg: [87.5, 0.9]
    tasks:
      close_jar:                   [100.0, 0.0]
      reach_and_drag:              [100.0, 0.0]
      insert_onto_square_peg:      [85.3, 6.1]
      meat_off_grill:              [100.0, 0.0]
      open_drawer:                 [96.0, 0.0]
      place_cups:                  [54.7, 2.3]
      place_wine_at_rack_location: [93.3, 8.3]
      push_buttons:                [100.0, 0.0]
      put_groceries_in_cupboard:   [85.3, 4.6]
      put_item_in_drawer:          [96.0, 6.9]
      put_money_in_safe:           [100.0, 0.0]
      light_bulb_in:               [92.0, 0.0]
      slide_block_to_color_target: [92.0, 0.0]
      place_shape_in_shape_sorter: [57.3, 8.3]
      stack_blocks:                [76.0, 6.9]
      stack_cups:                  [56.0, 6.9]
      sweep_to_dustpan_of_size:    [100.0, 0.0]
      turn_tap:                    [90.7, 4.6]
