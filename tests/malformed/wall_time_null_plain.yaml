# null in a plain file: refused too (the same spelling, off, in every route).
name: wall_time_null_plain
components: {}
connections: []
simulation: {max_wall_time: null}
