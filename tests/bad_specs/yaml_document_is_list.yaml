# expect: (document): must be a mapping of keys, got a list
- syncgen: 1
- name: rig4
