# @package _global_
# What every controller's tuning shares (included by the tuning/<controller>.yaml files of the baselines
# study): the architectures' search (tuning/search), on plants that differ per seed (plant=model_error:
# each tuning seed its own arm), the controller as its file sets it (as variant=baselines/<controller> does).
defaults:
  - /experiment/tuning/search
  - override /plant: model_error
