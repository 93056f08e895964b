format: lexibench-zoo-card/1
name: bridgevla-seen
kind: policy
backbone: bridgevla
suite: seen
description: BridgeVLA-style keyframe policy at CPU scale (frozen EfficientNet-Lite0 view tower and MiniLM text
  tokens, a 4-layer 96-d fusion Transformer, 590,141 trainable parameters; docs/backbones-vla.md) trained on the
  18 seen tasks' expert demos, 20 per task
status: final
status_note: the 30,000-step schedule is done at 46.7% seen (goal 80%); the seen curve rose about 0.5
  points per 1,000 steps (37.4, 38.9, 42.2, 46.7 at 7,981, 10,314, 16,887, 30,000; unseen 27.5, 29.2, 35.0, 33.3);
  135 of 156 seen failures at 16,887 and 122 of 144 at 30,000 are timeouts (the policy keeps moving without
  finishing). The next entry should change the data (more demos per task) rather than the step count
training:
  command: lexibench train policy --backbone bridgevla --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed
    0 --zoo bridgevla-seen --threads 1 --stop-after 128 --quiet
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
    demos_per_task: 20
    per_task: null
    samples: 2336
    regenerate: lexibench demos collect --suite seen --per-task 20 --workers 2 --out DEMOS
    digest: d8177f14a544e32a
  schedule:
    steps_planned: 30000
    steps_done: 30000
    batch_size: 16
    lr: 0.001
    weight_decay: 0.0001
    warmup_steps: 100
    decay: cosine to 10% over steps_planned
    seed: 0
    augment: true
  stints:
  - start_step: 0
    end_step: 2668
    wall_s: 2461.9
    machine: 2 CPU cores, 24 GiB, x86_64
    device: cpu
    threads: 1
    commit: c53042dddcff
    date: '2026-12-20T12:08:49+00:00'
    command: lexibench train policy --backbone bridgevla --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed
      0 --zoo bridgevla-seen --threads 1 --stop-after 128 --quiet
  - start_step: 2668
    end_step: 7981
    wall_s: 3121.6
    machine: 2 CPU cores, 24 GiB, x86_64
    device: cpu
    threads: 2
    commit: 0045b0874085-dirty
    date: '2026-12-20T13:01:04+00:00'
    command: lexibench train policy --backbone bridgevla --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed
      0 --zoo bridgevla-seen --threads 2 --stop-after 52 --quiet
  - start_step: 7981
    end_step: 10314
    wall_s: 3790.2
    machine: 2 CPU cores, 24 GiB, x86_64 AVX2
    device: cpu
    threads: 2
    commit: 168399c0c412-dirty
    date: '2026-12-21T20:07:39+00:00'
    command: lexibench train policy --backbone bridgevla --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed
      0 --zoo bridgevla-seen --threads 2 --stop-after 106 --quiet
    demos_digest: ec40ca2b59cf7b3d
  - start_step: 10314
    end_step: 16887
    wall_s: 5100.4
    machine: 2 CPU cores, 24 GiB, x86_64 AVX512
    device: cpu
    threads: 2
    commit: 2ae600053784-dirty
    date: '2026-12-22T02:28:55+00:00'
    command: lexibench train policy --backbone bridgevla --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed
      0 --zoo bridgevla-seen --threads 2 --stop-after 85 --quiet
    demos_digest: 9f24f13ec61f7d1e
  - start_step: 16887
    end_step: 30000
    wall_s: 3818.3
    machine: 2 CPU cores, 24 GiB, x86_64 AVX512
    device: cpu
    threads: 2
    commit: 0a8c712c0267
    date: '2026-12-24T02:54:09+00:00'
    command: lexibench train policy --backbone bridgevla --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed
      0 --zoo bridgevla-seen --threads 2 --stop-after 105 --quiet
    demos_digest: d8177f14a544e32a
evaluation:
  step: 30000
  command: lexibench run --suite seen --backbone bridgevla --backbone-option checkpoint=zoo:bridgevla-seen --seeds
    0,1,2 --episodes 5 && lexibench run --suite unseen --backbone bridgevla --backbone-option checkpoint=zoo:bridgevla-seen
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
      mean: 33.33
      std: 5.2
    seen:
      mean: 46.67
      std: 2.94
    overall:
      mean: 42.56
      std: 1.94
  tasks:
    close_jar:
      mean: 53.33
      std: 23.09
    light_bulb_in:
      mean: 33.33
      std: 11.55
    open_drawer:
      mean: 93.33
      std: 11.55
    place_cups:
      mean: 6.67
      std: 11.55
    place_shape_in_shape_sorter:
      mean: 46.67
      std: 11.55
    push_buttons:
      mean: 26.67
      std: 11.55
    put_groceries_in_cupboard:
      mean: 100.0
      std: 0.0
    reach_and_drag:
      mean: 6.67
      std: 11.55
    slide_block_to_color_target:
      mean: 33.33
      std: 11.55
    stack_blocks:
      mean: 13.33
      std: 11.55
    place_wine_at_rack_location:
      mean: 33.33
      std: 11.55
    sweep_to_dustpan_of_size:
      mean: 20.0
      std: 20.0
    insert_onto_square_peg:
      mean: 13.33
      std: 23.09
    meat_off_grill:
      mean: 93.33
      std: 11.55
    put_item_in_drawer:
      mean: 66.67
      std: 30.55
    put_money_in_safe:
      mean: 80.0
      std: 20.0
    stack_cups:
      mean: 20.0
      std: 0.0
    turn_tap:
      mean: 100.0
      std: 0.0
    close_drawer:
      mean: 46.67
      std: 11.55
    open_jar:
      mean: 0.0
      std: 0.0
    pick_up_cup:
      mean: 80.0
      std: 0.0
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
      mean: 40.0
      std: 34.64
    press_switch:
      mean: 100.0
      std: 0.0
  date: '2026-12-24T03:03:11+00:00'
  commit: 60b3f538c673
  runs:
  - seen
  - unseen
history:
- step: 7981
  date: '2026-12-20T13:14:31+00:00'
  evaluation: unseen 27.5 ± 4.3, seen 37.4 ± 1.7, overall 34.4 ± 2.5 (seen+unseen, 3 seeds x 5 episodes)
  note: 'first zoo entry: two stints, lr still 0.86x its peak (cosine over the planned 30,000 steps)'
- step: 10314
  date: '2026-12-21T20:49:00+00:00'
  evaluation: unseen 29.2 ± 3.8, seen 38.9 ± 3.3, overall 35.9 ± 3.5 (seen+unseen, 3 seeds x 5 episodes)
  note: third stint on an AVX2-only 2-core machine (1.6 s/step); seen +1.5 points over step 7,981, within the seed
    spread
- step: 16887
  date: '2026-12-22T02:49:58+00:00'
  evaluation: unseen 35.0 ± 7.5, seen 42.2 ± 1.1, overall 40.0 ± 2.0 (seen+unseen, 3 seeds x 5 episodes)
  note: 4th stint on an AVX-512 machine (0.46-0.51 s/step undisturbed); demos digest 9f24f13ec61f7d1e
- step: 30000
  date: '2026-12-24T03:03:11+00:00'
  evaluation: unseen 33.3 ± 5.2, seen 46.7 ± 2.9, overall 42.6 ± 1.9 (seen+unseen, 3 seeds x 5 episodes)
  note: 5th stint (schedule finished) on an AVX-512 machine (0.25-0.36 s/step); demos digest d8177f14a544e32a; evaluated
    in 7.5 min with 2 workers beside the test suite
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
module: lexibench_plugins.backbones.bridgevla
subtask_codes: false
