# @package _global_
# debug=dry: print the resolved config and exit; nothing is built, run or written
dry_run: true
