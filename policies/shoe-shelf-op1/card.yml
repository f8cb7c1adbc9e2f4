description: 'screw: residual PPO on the Grid Search (steps-until-success reward),
  trained on the simulation before its validity fixes; on the fixed simulation no
  better than the Grid (docs/rl.md)'
source: baselines/rl/timereward_grid_shoe_shelf_op1_500k/best_model.zip
source_sha256: 9e8abb8d743c67389528137b393f35647003ef776b1b36d9493c249fb07e89cf
