// The generated q16 DSARL kernel, compiled into the vcan programs without
// sanitizers (why: tests/CMakeLists.txt, "The same programs with the
// generated q16 DSARL kernel built in").
#include "dsarl_invisible_q16.cpp"
