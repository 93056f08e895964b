name: smoke
description: three quick ManiSkill tasks, one seed, two episodes each (about a minute with the expert)
simulator: maniskill
seeds: [0]
episodes: 2
max_keyframes: 10
tasks:
  - name: pick_cube
    sim_task: PickCube-v1
    split: seen
    category: object transport and placement
    instruction: pick up the red cube and move it to the green sphere
    variations:
      - grasp the red block and bring it to the green ball
      - lift the cube and hold it at the green target
  - name: stack_cube
    sim_task: StackCube-v1
    split: seen
    category: object transport and placement
    instruction: stack the red cube on top of the green cube
    variations:
      - put the red block onto the green block
  - name: push_cube
    sim_task: PushCube-v1
    split: unseen
    category: non-prehensile
    instruction: push the cube onto the red and white target
    variations:
      - slide the block forward onto the target
