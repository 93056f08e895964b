format: lexibench-zoo-card/1
name: bridgevla-seen-100
kind: policy
backbone: bridgevla
suite: seen
description: 'BridgeVLA-style keyframe policy at CPU scale (the architecture and config of zoo/bridgevla-seen: frozen
  EfficientNet-Lite0 view tower and MiniLM text tokens, a 4-layer 96-d fusion Transformer, 590,141 trainable parameters;
  docs/backbones-vla.md) started from zoo/bridgevla-seen''s final weights and trained on the 18 seen tasks'' expert
  demos, 100 per task (the paper''s count)'
status: final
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
    steps_done: 30000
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
  - start_step: 20085
    end_step: 30000
    wall_s: 5065.6
    machine: 2 CPU cores, 24 GiB, x86_64 AVX2
    device: cpu
    threads: 2
    commit: 4f603e17be7b
    date: '2026-12-25T10:24:59+00:00'
    command: lexibench train policy --backbone bridgevla --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed
      0 --zoo bridgevla-seen-100 --init-from zoo:bridgevla-seen --threads 2 --stop-after 85
    demos_digest: 871e63967d1124d2
evaluation:
  step: 30000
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
      mean: 25.83
      std: 5.2
    seen:
      mean: 58.15
      std: 1.28
    overall:
      mean: 48.21
      std: 1.6
  tasks:
    close_jar:
      mean: 60.0
      std: 20.0
    light_bulb_in:
      mean: 46.67
      std: 11.55
    open_drawer:
      mean: 100.0
      std: 0.0
    place_cups:
      mean: 20.0
      std: 34.64
    place_shape_in_shape_sorter:
      mean: 60.0
      std: 20.0
    push_buttons:
      mean: 66.67
      std: 11.55
    put_groceries_in_cupboard:
      mean: 100.0
      std: 0.0
    reach_and_drag:
      mean: 33.33
      std: 23.09
    slide_block_to_color_target:
      mean: 53.33
      std: 23.09
    stack_blocks:
      mean: 53.33
      std: 23.09
    place_wine_at_rack_location:
      mean: 40.0
      std: 20.0
    sweep_to_dustpan_of_size:
      mean: 46.67
      std: 11.55
    insert_onto_square_peg:
      mean: 6.67
      std: 11.55
    meat_off_grill:
      mean: 100.0
      std: 0.0
    put_item_in_drawer:
      mean: 73.33
      std: 23.09
    put_money_in_safe:
      mean: 60.0
      std: 20.0
    stack_cups:
      mean: 26.67
      std: 11.55
    turn_tap:
      mean: 100.0
      std: 0.0
    close_drawer:
      mean: 13.33
      std: 23.09
    open_jar:
      mean: 0.0
      std: 0.0
    pick_up_cup:
      mean: 86.67
      std: 11.55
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
      mean: 20.0
      std: 20.0
    press_switch:
      mean: 86.67
      std: 11.55
  date: '2026-12-25T10:41:41+00:00'
  commit: 4f603e17be7b-dirty
  runs:
  - b100d-seen
  - b100d-unseen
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
- step: 30000
  date: '2026-12-25T10:41:41+00:00'
  evaluation: unseen 25.8 ± 5.2, seen 58.1 ± 1.3, overall 48.2 ± 1.6 (seen+unseen, 3 seeds x 5 episodes)
  note: 'schedule done (30,000 steps): seen 58.1 against 57.0 at step 20,085, within the seeds'' spread; unseen
    fell 34.2 -> 25.8'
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
status_note: 'final: the 30,000-step schedule is done at 58.1% seen (goal 80%). Seen curve 50.0, 57.0, 58.1 at steps
  6,333, 20,085, 30,000 (unseen 33.3, 34.2, 25.8): the last 10,000 steps, at a decaying learning rate, gained 1.1
  points, within the seeds'' spread, so this size and recipe have plateaued. Fit on held-out demos is close to fit
  on the training demos (benchmarks/diagnose_fit.py on close_jar, place_shape_in_shape_sorter and slide_block_to_color_target
  at step 20,250: median position error 0.38 cm train, 0.40 cm held-out; under 2 cm 90% train, 85% held-out), so
  more demos would not help much; one keyframe in ten off by over 2 cm compounds over an episode''s 5-8 keyframes,
  and 92 of the 113 seen failures are timeouts (the policy keeps moving without finishing). What would lift it:
  more capacity (dim 96 -> 192 or depth 4 -> 8; an A/B on the study tasks first), views larger than 64 px, or GPU
  stints; the paper''s pretrained VLM backbone is out of reach here'
