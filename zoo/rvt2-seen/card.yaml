format: lexibench-zoo-card/1
name: rvt2-seen
kind: policy
backbone: rvt2
suite: seen
description: RVT-2-style coarse-to-fine keyframe policy at CPU scale (3 orthographic virtual views, stage 2 in a
  4x zoomed cube, autoregressive rotation, 846,784 parameters; docs/backbones.md) trained on the 18 seen tasks'
  expert demos, 20 per task
status: final
status_note: 'plateau, final at step 22,610: the schedule was trained on to 30,000 steps (22,610 -> 22,750 ->
  30,000, 3,219 s on a 2-core AVX2 machine) and measured on the same plan at seen 34.44 ± 3.33 (93/270) and unseen
  19.17 ± 2.89 (23/120), no gain over step 22,610 (seen 92/270, unseen 28/120), so the entry keeps the weights of
  step 22,610 and its optimizer state is dropped. Curve (seen / unseen): 29.3 / 23.3 at 13,447, 34.1 / 23.3 at
  22,610, 34.4 / 19.2 at 30,000. What limits it: at 30,000, 158 of the 177 seen failures are timeouts (the
  policy keeps moving without finishing; 19 unreachable poses), and unseen failures are 57 timeouts and 40
  unreachable poses. More steps of this recipe do not help; the next rvt2 entry should change the data (demos
  per task, docs/results.md) or the model'
training:
  command: lexibench train policy --backbone rvt2 --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed 0 --zoo
    rvt2-seen --threads 2 --stop-after 40 --quiet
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
    digest: d8177f14a544e32a
    regenerate: lexibench demos collect --suite seen --per-task 20 --workers 2 --out DEMOS
  schedule:
    steps_planned: 30000
    steps_done: 22610
    batch_size: 16
    lr: 0.001
    weight_decay: 0.0001
    warmup_steps: 100
    decay: cosine to 10% over steps_planned
    seed: 0
    augment: true
  stints:
  - start_step: 0
    end_step: 13447
    wall_s: 2400.8
    machine: 2 CPU cores, 24 GiB, x86_64 AVX512
    device: cpu
    threads: 2
    commit: 3f87cc1d2489
    date: '2026-12-24T03:44:32+00:00'
    command: lexibench train policy --backbone rvt2 --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed 0
      --zoo rvt2-seen --threads 2 --stop-after 40 --quiet
    demos_digest: d8177f14a544e32a
  - start_step: 13447
    end_step: 22610
    wall_s: 1080.7
    machine: 2 CPU cores, 24 GiB, x86_64 AVX512
    device: cpu
    threads: 2
    commit: 114476b5958f
    date: '2026-12-24T04:12:50+00:00'
    command: lexibench train policy --backbone rvt2 --suite seen --demos DEMOS --steps 30000 --lr 1e-3 --seed 0
      --zoo rvt2-seen --threads 2 --stop-after 18 --quiet
    demos_digest: d8177f14a544e32a
evaluation:
  step: 22610
  command: lexibench run --suite seen --backbone rvt2 --backbone-option checkpoint=zoo:rvt2-seen --seeds 0,1,2 --episodes
    5 && lexibench run --suite unseen --backbone rvt2 --backbone-option checkpoint=zoo:rvt2-seen --seeds 0,1,2 --episodes
    5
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
      mean: 23.33
      std: 6.29
    seen:
      mean: 34.07
      std: 0.64
    overall:
      mean: 30.77
      std: 2.31
  tasks:
    close_jar:
      mean: 13.33
      std: 11.55
    light_bulb_in:
      mean: 26.67
      std: 11.55
    open_drawer:
      mean: 86.67
      std: 23.09
    place_cups:
      mean: 6.67
      std: 11.55
    place_shape_in_shape_sorter:
      mean: 26.67
      std: 30.55
    push_buttons:
      mean: 0.0
      std: 0.0
    put_groceries_in_cupboard:
      mean: 73.33
      std: 11.55
    reach_and_drag:
      mean: 13.33
      std: 11.55
    slide_block_to_color_target:
      mean: 13.33
      std: 11.55
    stack_blocks:
      mean: 13.33
      std: 11.55
    place_wine_at_rack_location:
      mean: 26.67
      std: 23.09
    sweep_to_dustpan_of_size:
      mean: 6.67
      std: 11.55
    insert_onto_square_peg:
      mean: 0.0
      std: 0.0
    meat_off_grill:
      mean: 73.33
      std: 11.55
    put_item_in_drawer:
      mean: 73.33
      std: 30.55
    put_money_in_safe:
      mean: 66.67
      std: 11.55
    stack_cups:
      mean: 6.67
      std: 11.55
    turn_tap:
      mean: 86.67
      std: 11.55
    close_drawer:
      mean: 0.0
      std: 0.0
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
      mean: 20.0
      std: 20.0
    press_switch:
      mean: 93.33
      std: 11.55
  date: '2026-12-24T04:19:46+00:00'
  commit: 114476b5958f
  runs:
  - rvt2-seen-2
  - rvt2-unseen-2
history:
- step: 13447
  date: '2026-12-24T03:52:48+00:00'
  evaluation: unseen 23.3 ± 3.8, seen 29.3 ± 3.4, overall 27.4 ± 3.1 (seen+unseen, 3 seeds x 5 episodes)
  note: 'first stint (13,447 of 30,000 steps, 2,398 s on a 2-core AVX-512 machine beside the test suite); best rvt2
    before: seen 12.2 at 7,000 steps (2026-12-13, outside the zoo)'
- step: 22610
  date: '2026-12-24T04:19:46+00:00'
  evaluation: unseen 23.3 ± 6.3, seen 34.1 ± 0.6, overall 30.8 ± 2.3 (seen+unseen, 3 seeds x 5 episodes)
  note: second stint (13,447 -> 22,610 steps, 0.12 s/step undisturbed on a 2-core AVX-512 machine)
- step: 30000
  date: '2026-12-25T01:00:09+00:00'
  evaluation: unseen 19.2 ± 2.9, seen 34.4 ± 3.3, overall 29.7 (seen+unseen, 3 seeds x 5 episodes)
  note: 'third stint (22,610 -> 30,000 steps, the schedule''s end; 0.25 s/step undisturbed on a 2-core AVX2
    machine; demos digest d541080dfa90c303): no gain, weights not kept (the entry stays at step 22,610)'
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
  views:
  - top
  - front
  - right
  resolution: 64
  patch: 8
  d_model: 64
  heads: 4
  view_layers: 1
  cross_layers: 2
  feat_channels: 32
  head_hidden: 256
  sigma: 1.5
  fine_resolution: 48
  fine_patch: 6
  zoom: 4.0
  train_noise: 0.03
  bin_embed: 32
