# expect: (document): must be a mapping of keys, got a string
syncgen version one
