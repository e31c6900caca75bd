# Low-level fine-tuning env (second CPO stage, config/train/lowlevel_cpo_onset.yaml): as
# config/train/lowlevel_env.yaml, with a cost that counts contacts rather than their length.
base: config/train/lowlevel_env.yaml   # this file names what it changes
contact_cost: 0.2             # a tick in contact costs what a near miss does ...
onset_cost: 1.0               # ... and each new contact 1: the cost counts collisions, as SRN does
