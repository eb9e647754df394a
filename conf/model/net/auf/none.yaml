# no AUF head (an empty node: PyramidMVSNet treats it as None)
