# null through extends removes the entry (back to mu = 1.0): ambiguous, refused; `off` is the spelling.
extends: ../../scenarios/paper_2d.yaml
judgement: {friction_limit: null}
