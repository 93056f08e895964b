format: lexibench-zoo-card/1
name: bridgevla_pp-seen
kind: policy
backbone: bridgevla_pp
suite: seen
description: 'BridgeVLA++-style keyframe policy at CPU scale: zoo/bridgevla-seen-100''s model (frozen EfficientNet-Lite0
  view tower and MiniLM text tokens, a 4-layer 96-d fusion Transformer) plus an episode memory of the last 4 keyframes''
  pooled features as extra tokens (609,053 trainable parameters; docs/backbones-vla.md), started from bridgevla-seen-100''s
  final weights (every BridgeVLA weight; the memory fresh) and fine-tuned on the 18 seen tasks'' expert demos, 100
  per task, on a 10,000-step schedule at lr 3e-4'
status: training
training:
  command: lexibench train policy --backbone bridgevla_pp --suite seen --demos DEMOS --steps 10000 --lr 3e-4 --seed
    0 --zoo bridgevla_pp-seen --init-from zoo:bridgevla-seen-100 --threads 2 --stop-after 35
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
    steps_planned: 10000
    steps_done: 3618
    batch_size: 16
    lr: 0.0003
    weight_decay: 0.0001
    warmup_steps: 100
    decay: cosine to 10% over steps_planned
    seed: 0
    augment: true
    init_from:
      checkpoint: zoo:bridgevla-seen-100
      step: 30000
  stints:
  - start_step: 0
    end_step: 3618
    wall_s: 2102.0
    machine: 2 CPU cores, 24 GiB, x86_64 AVX2
    device: cpu
    threads: 2
    commit: 4f603e17be7b-dirty
    date: '2026-12-25T11:15:52+00:00'
    command: lexibench train policy --backbone bridgevla_pp --suite seen --demos DEMOS --steps 10000 --lr 3e-4 --seed
      0 --zoo bridgevla_pp-seen --init-from zoo:bridgevla-seen-100 --threads 2 --stop-after 35
    demos_digest: 871e63967d1124d2
evaluation:
  step: 3618
  command: lexibench run --suite seen --backbone bridgevla_pp --backbone-option checkpoint=zoo:bridgevla_pp-seen
    --seeds 0,1,2 --episodes 5 && lexibench run --suite unseen --backbone bridgevla_pp --backbone-option checkpoint=zoo:bridgevla_pp-seen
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
      mean: 32.5
      std: 2.5
    seen:
      mean: 58.89
      std: 4.84
    overall:
      mean: 50.77
      std: 3.35
  tasks:
    close_jar:
      mean: 80.0
      std: 20.0
    light_bulb_in:
      mean: 46.67
      std: 11.55
    open_drawer:
      mean: 93.33
      std: 11.55
    place_cups:
      mean: 13.33
      std: 11.55
    place_shape_in_shape_sorter:
      mean: 73.33
      std: 46.19
    push_buttons:
      mean: 60.0
      std: 0.0
    put_groceries_in_cupboard:
      mean: 100.0
      std: 0.0
    reach_and_drag:
      mean: 6.67
      std: 11.55
    slide_block_to_color_target:
      mean: 60.0
      std: 20.0
    stack_blocks:
      mean: 66.67
      std: 23.09
    place_wine_at_rack_location:
      mean: 13.33
      std: 23.09
    sweep_to_dustpan_of_size:
      mean: 60.0
      std: 20.0
    insert_onto_square_peg:
      mean: 6.67
      std: 11.55
    meat_off_grill:
      mean: 100.0
      std: 0.0
    put_item_in_drawer:
      mean: 80.0
      std: 0.0
    put_money_in_safe:
      mean: 60.0
      std: 40.0
    stack_cups:
      mean: 40.0
      std: 20.0
    turn_tap:
      mean: 100.0
      std: 0.0
    close_drawer:
      mean: 6.67
      std: 11.55
    open_jar:
      mean: 0.0
      std: 0.0
    pick_up_cup:
      mean: 100.0
      std: 0.0
    phone_on_base:
      mean: 0.0
      std: 0.0
    basketball_in_hoop:
      mean: 0.0
      std: 0.0
    put_knife_on_chopping_board:
      mean: 13.33
      std: 11.55
    lamp_on:
      mean: 40.0
      std: 20.0
    press_switch:
      mean: 100.0
      std: 0.0
  date: '2026-12-25T11:30:30+00:00'
  commit: 93c14f18b802
  runs:
  - pp1-seen
  - pp1-unseen
history:
- step: 3618
  date: '2026-12-25T11:30:30+00:00'
  evaluation: unseen 32.5 ± 2.5, seen 58.9 ± 4.8, overall 50.8 ± 3.4 (seen+unseen, 3 seeds x 5 episodes)
  note: 'first stint: 3,618 of 10,000 steps from zoo:bridgevla-seen-100 (step 30,000) at lr 3e-4; seen 159/270 against
    the base''s 157/270 and bridgevla_pp''s 28.9 before the zoo'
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
  memory_size: 4
status_note: 'one stint: 3,618 of 10,000 steps (0.58 s/step on 2 AVX2 cores); seen 58.9 (159/270), unseen 32.5 (39/120)
  against its base bridgevla-seen-100''s 58.1 / 25.8 and bridgevla_pp''s best before the zoo, 28.9 seen (5,000 steps
  from scratch). Seen failures: 80 timeouts, 31 execution failures. Resume with the card''s command on DEMOS = the
  100-per-task set; about 6,400 steps remain (~60 min here). Whether the memory adds anything beyond the base is
  within the seeds'' spread so far'
