# paper_3d.yaml with Coulomb tips, mu_s = mu_k = 1 (a finger pad's friction, the judgement's limit):
# does the 5 mm plate's grasp hold when the tips may slip? Its rolling rest state needs |lambda|/f = 0.58.
# The tips start just touching (dx = 0, f = 0) while rolling would need tangential force: both start
# in slip, stick within milliseconds and keep sticking (docs/contact-modes.md, 3-D cone).
# Shortened to 5 s: the full 400 s run (extends' stop_time) is `--set simulation.stop_time=400`.
name: paper_3d_coulomb
description: "Paper Sec. VI: 3-D blind grasp, 5 mm plate, Coulomb tips (mu_s = mu_k = 1)"
extends: paper_3d.yaml

components:
  tip1: {contact: coulomb, mu_s: 1.0, mu_k: 1.0}
  tip2: {contact: coulomb, mu_s: 1.0, mu_k: 1.0}

simulation:
  stop_time: 5.0
