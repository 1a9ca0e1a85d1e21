# No assistant: the pilot flies solo (the paired baseline of every cell).
name: none
_target_: null
