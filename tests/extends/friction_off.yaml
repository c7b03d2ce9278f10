# Friction not judged, through extends: `off` (null here would remove the entry: refused).
name: friction_off
extends: ../../scenarios/paper_2d.yaml
judgement: {friction_limit: off}
