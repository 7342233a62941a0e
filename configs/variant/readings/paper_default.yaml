# @package _global_
# The defaults of the docs' "Reading the paper" table, unchanged (the study's reference row).
