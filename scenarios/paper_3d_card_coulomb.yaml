# paper_3d_card.yaml with Coulomb tips, mu_s = mu_k = 1: the softened card's rolling rest state needs
# |lambda|/f = 3.0, more than a pad gives, so the tips slip (docs/contact-modes.md, 3-D cone).
# Shortened to 5 s (paper_3d_card runs 60 s).
name: paper_3d_card_coulomb
description: "Paper Sec. VI: 3-D blind grasp, 1 mm card with softened tips, Coulomb tips (mu_s = mu_k = 1)"
extends: paper_3d_card.yaml

components:
  tip1: {contact: coulomb, mu_s: 1.0, mu_k: 1.0}
  tip2: {contact: coulomb, mu_s: 1.0, mu_k: 1.0}

simulation:
  stop_time: 5.0
