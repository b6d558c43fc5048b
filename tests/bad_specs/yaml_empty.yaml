# expect: the file holds no YAML document
# nothing but comments
