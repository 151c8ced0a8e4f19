# @package _global_
# The heel-strike trigger with the segmentation entry's own settings (the default). A preset adds
# nothing itself: conf/config.yaml merges conf/trigger_settings/<segmentation>_<preset>.yaml
# into the segmentation node when that file exists (Hydra's optional defaults entry).
