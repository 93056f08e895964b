# The paper's module ablation (Table 2, tab:module_ablation): every arm on one plan, gains against the base
# backbone with paired tests. `lexibench ablate --backbone NAME` uses this file; the lexicon plugin builds what
# each arm needs (cached): the VQAA variant named by codebook_variant, its adapter and code-conditioned policy.
name: table2
description: "LexiconVLA module ablation (paper Table 2): planner, codebooks, global / detail codebook, V3A"
backbone: bridgevla
arms:
  - name: base backbone
    lexicon: false
  - name: LexiconVLA (full)
    lexicon: true
  # codes retrieved once from the full task instruction, a single pass without MONITOR
  - name: w/o planner
    lexicon: true
    wrapper_options: {no_planner: true}
  # the planner's subtask instructions, no code conditioning: the subtask-only control (same demos)
  - name: w/o codebooks
    lexicon: true
    wrapper_options: {no_codebooks: true}
  - name: w/o global codebook
    lexicon: true
    wrapper_options: {no_global: true, codebook_variant: no-global}
  - name: w/o detail codebook
    lexicon: true
    wrapper_options: {no_detail: true, codebook_variant: no-detail}
  - name: w/o V3A
    lexicon: true
    wrapper_options: {codebook_variant: no-v3a}
