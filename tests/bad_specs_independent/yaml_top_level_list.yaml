# path: - @ -
# the spec written as a list
- syncgen: 1
- name: bad_yaml
