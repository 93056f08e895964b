format: lexibench-zoo-card/1
name: bridgevla-seen-100
kind: policy
backbone: bridgevla
suite: seen
description: 'BridgeVLA-style keyframe policy at CPU scale (the architecture and config of zoo/bridgevla-seen: frozen
  EfficientNet-Lite0 view tower and MiniLM text tokens, a 4-layer 96-d fusion Transformer, 590,141 trainable parameters;
  docs/backbones-vla.md) started from zoo/bridgevla-seen''s final weights and trained on the 18 seen tasks'' expert
  demos, 100 per task (the paper''s count)'
status: training
training:
  command: lexibench train policy --backbone bridgevla --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed
    0 --zoo bridgevla-seen-100 --init-from zoo:bridgevla-seen --threads 2 --stop-after 60 --quiet
  data:
    suite: seen
    tasks:
    - close_jar
    - light_bulb_in
    - open_drawer
    - place_cups
    - place_shape_in_shape_sorter
    - push_buttons
    - put_groceries_in_cupboard
    - reach_and_drag
    - slide_block_to_color_target
    - stack_blocks
    - place_wine_at_rack_location
    - sweep_to_dustpan_of_size
    - insert_onto_square_peg
    - meat_off_grill
    - put_item_in_drawer
    - put_money_in_safe
    - stack_cups
    - turn_tap
    demos_per_task: 100
    per_task: null
    samples: 11706
    digest: 871e63967d1124d2
    regenerate: lexibench demos collect --suite seen --per-task 100 --workers 2 --out DEMOS
  schedule:
    steps_planned: 30000
    steps_done: 20085
    batch_size: 16
    lr: 0.001
    weight_decay: 0.0001
    warmup_steps: 100
    decay: cosine to 10% over steps_planned
    seed: 0
    augment: true
    init_from:
      checkpoint: zoo:bridgevla-seen
      step: 30000
  stints:
  - start_step: 0
    end_step: 6333
    wall_s: 3600.3
    machine: 2 CPU cores, 24 GiB, x86_64 AVX2
    device: cpu
    threads: 2
    commit: ee2e70b821d9-dirty
    date: '2026-12-25T04:47:56+00:00'
    command: lexibench train policy --backbone bridgevla --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed
      0 --zoo bridgevla-seen-100 --init-from zoo:bridgevla-seen --threads 2 --stop-after 60 --quiet
    demos_digest: 871e63967d1124d2
  - start_step: 6333
    end_step: 20085
    wall_s: 6601.9
    machine: 2 CPU cores, 24 GiB, x86_64 AVX2
    device: cpu
    threads: 2
    commit: 26f1c7b157df
    date: '2026-12-25T07:49:30+00:00'
    command: lexibench train policy --backbone bridgevla --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed
      0 --zoo bridgevla-seen-100 --init-from zoo:bridgevla-seen --threads 2 --stop-after 110
    demos_digest: 871e63967d1124d2
evaluation:
  step: 20085
  command: lexibench run --suite seen --backbone bridgevla --backbone-option checkpoint=zoo:bridgevla-seen-100 --seeds
    0,1,2 --episodes 5 && lexibench run --suite unseen --backbone bridgevla --backbone-option checkpoint=zoo:bridgevla-seen-100
    --seeds 0,1,2 --episodes 5
  plan:
    suite: seen+unseen
    seeds:
    - 0
    - 1
    - 2
    episodes: 5
    tasks: 26
  groups:
    unseen:
      mean: 34.17
      std: 5.2
    seen:
      mean: 57.04
      std: 5.13
    overall:
      mean: 50.0
      std: 2.04
  tasks:
    close_jar:
      mean: 86.67
      std: 11.55
    light_bulb_in:
      mean: 53.33
      std: 11.55
    open_drawer:
      mean: 93.33
      std: 11.55
    place_cups:
      mean: 0.0
      std: 0.0
    place_shape_in_shape_sorter:
      mean: 80.0
      std: 20.0
    push_buttons:
      mean: 60.0
      std: 20.0
    put_groceries_in_cupboard:
      mean: 100.0
      std: 0.0
    reach_and_drag:
      mean: 20.0
      std: 0.0
    slide_block_to_color_target:
      mean: 53.33
      std: 11.55
    stack_blocks:
      mean: 53.33
      std: 11.55
    place_wine_at_rack_location:
      mean: 26.67
      std: 30.55
    sweep_to_dustpan_of_size:
      mean: 53.33
      std: 30.55
    insert_onto_square_peg:
      mean: 6.67
      std: 11.55
    meat_off_grill:
      mean: 100.0
      std: 0.0
    put_item_in_drawer:
      mean: 66.67
      std: 11.55
    put_money_in_safe:
      mean: 53.33
      std: 11.55
    stack_cups:
      mean: 20.0
      std: 0.0
    turn_tap:
      mean: 100.0
      std: 0.0
    close_drawer:
      mean: 66.67
      std: 23.09
    open_jar:
      mean: 0.0
      std: 0.0
    pick_up_cup:
      mean: 73.33
      std: 30.55
    phone_on_base:
      mean: 0.0
      std: 0.0
    basketball_in_hoop:
      mean: 0.0
      std: 0.0
    put_knife_on_chopping_board:
      mean: 0.0
      std: 0.0
    lamp_on:
      mean: 33.33
      std: 23.09
    press_switch:
      mean: 100.0
      std: 0.0
  date: '2026-12-25T08:04:32+00:00'
  commit: 26f1c7b157df-dirty
  runs:
  - b100c-seen
  - b100c-unseen
history:
- step: 6333
  date: '2026-12-25T05:04:04+00:00'
  evaluation: unseen 33.3 ± 8.8, seen 50.0 ± 1.9, overall 44.9 ± 2.9 (seen+unseen, 3 seeds x 5 episodes)
  note: 'first stint: 6,333 of 30,000 steps on 100 demos per task, from zoo:bridgevla-seen (step 30,000); seen 135/270
    (118 timeouts, 17 execution failures), above bridgevla-seen''s 46.67 (126/270)'
- step: 20085
  date: '2026-12-25T08:04:32+00:00'
  evaluation: unseen 34.2 ± 5.2, seen 57.0 ± 5.1, overall 50.0 ± 2.0 (seen+unseen, 3 seeds x 5 episodes)
  note: second stint on a 2-core AVX2 machine (0.48 s/step undisturbed); lr at 0.32x its peak
config:
  scene_centre:
  - 0.0
  - 0.0
  - 0.3
  scene_half: 0.45
  num_points: 8192
  cameras:
  - front
  - wrist
  num_rotation_bins: 72
  text_dim: 384
  image_size: 64
  views:
  - top
  - front
  - right
  image_encoder: efficientnet-lite0
  channels_last: true
  max_text_tokens: 24
  text: tokens
  dim: 96
  depth: 4
  heads: 4
  mlp_ratio: 2.0
  proprio_dim: 27
  zoom: 4.0
  stage2_noise: 0.03
  memory_size: 0
status_note: 'two stints: 20,085 of 30,000 steps (0.55 and 0.48 s/step on 2 AVX2 cores); seen 57.0 (154/270) at step
  20,085 against 50.0 (135/270) at 6,333 and 46.7 for bridgevla-seen; unseen 34.2 (41/120). Seen failures: 87 timeouts,
  29 execution failures (unreachable poses). Resume with the card''s command on DEMOS = the 100-per-task set (45 min
  to collect on 2 cores, 12 min more to build its samples); about 9,900 steps remain (~80 min here)'
