# path: - @ -
# holds no YAML document
# nothing here
