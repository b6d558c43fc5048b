# path: axes @ 6
# no axes at all
syncgen: 1
name: bad_axes
sample_time: 1.0e-4
axes: []
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control: {C: 60, law: {type: linear, K: 20}, observer_gain: 2000}
