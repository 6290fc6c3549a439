# Warnings are errors in our own code. Third-party headers come in as SYSTEM
# includes through their imported targets, so they do not trip this.
function(dsarl_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
    -Wno-sign-conversion -Werror)
endfunction()

# The world and ORCA must reproduce RVO2's float32 arithmetic bit for bit, so no
# fused multiply-add contraction and no fast-math anywhere in our code.
add_compile_options(-ffp-contract=off)
