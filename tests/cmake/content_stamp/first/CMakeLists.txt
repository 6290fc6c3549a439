# Only stamps INPUT: the stamp target lives in this directory.
dsarl_content_stamp(${INPUT} input_stamp)
