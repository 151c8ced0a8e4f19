# @package _global_
# The trigger settings of the real-time device (+experiment=realtime selects this preset):
# conf/trigger_settings/<segmentation>_realtime.yaml is merged into the segmentation node, so
# they apply under +experiment=realtime only and offline jobs keep the segmentation's defaults.
# trigger_preset=offline on the command line gives the device the offline trigger settings.
