// The program an image runs: called by the reset handler after startup
// (C++ forbids calling main itself). 0 ends the QEMU run with status 0.
#pragma once

int target_main();
