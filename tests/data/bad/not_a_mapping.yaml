# a list at the top level
- 1
- 2
