# cmake -DQEMU=... -DMACHINE=mps2-an386 -DELF=x.elf -DEXPECTED=expected.txt -DMIN_DECISIONS=200 -P run_qemu_compare.cmake
# Runs an on-target test image under QEMU (semihosting) and requires its
# "command", "decision" and "firmware" lines (firmware_run.hpp) to equal,
# byte for byte and in order, the host build's for the same snapshots, and at
# least MIN_DECISIONS decisions. With -DSTACK_BOUND_REPORT=<kernel>_report.json
# (M4), the most stack one decide() took on the target (painted around each
# call) must not exceed the codegen report's call-graph bound.
foreach(v QEMU MACHINE ELF EXPECTED MIN_DECISIONS)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "run_qemu_compare.cmake: -D${v}=... missing")
  endif()
endforeach()
execute_process(
  COMMAND ${QEMU} -M ${MACHINE} -nographic -monitor none -serial none
          -semihosting-config enable=on,target=native -kernel ${ELF}
  OUTPUT_VARIABLE out ERROR_VARIABLE out RESULT_VARIABLE rc TIMEOUT 800)  # semihosting writes to stderr
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${ELF} on ${MACHINE}: exit status ${rc}\n${out}")
endif()
set(compared "(command|decision|firmware) [^\n]*")
string(REGEX MATCHALL "${compared}" got "${out}")
file(STRINGS ${EXPECTED} expected REGEX "^${compared}")
file(STRINGS ${EXPECTED} expected_decisions REGEX "^decision ")
list(LENGTH got n_got)
list(LENGTH expected n_expected)
list(LENGTH expected_decisions n_decisions)
if(n_decisions LESS MIN_DECISIONS)
  message(FATAL_ERROR "${EXPECTED}: ${n_decisions} decisions, fewer than ${MIN_DECISIONS}")
endif()
if(NOT n_got EQUAL n_expected)
  message(FATAL_ERROR "${ELF} on ${MACHINE}: ${n_got} compared lines, the host build has ${n_expected}")
endif()
math(EXPR last "${n_expected} - 1")
foreach(i RANGE ${last})
  list(GET got ${i} g)
  list(GET expected ${i} e)
  if(NOT g STREQUAL e)
    message(FATAL_ERROR "${ELF} on ${MACHINE}: line ${i} differs from the host build\n target: ${g}\n host:   ${e}")
  endif()
endforeach()
string(REGEX MATCH "decide_stack_bytes [0-9]+" decide_stack "${out}")
if(DEFINED STACK_BOUND_REPORT)
  file(READ ${STACK_BOUND_REPORT} report)
  string(JSON bound ERROR_VARIABLE no_bound GET "${report}" footprint stack_bytes)
  if(no_bound OR NOT bound MATCHES "^[0-9]+$")
    message(FATAL_ERROR "${STACK_BOUND_REPORT} has no worst-case stack (footprint.stack_bytes): was arm-none-eabi-g++ "
      "installed when `dsarl codegen` made it? (${no_bound}${bound})")
  endif()
  if(NOT decide_stack MATCHES "^decide_stack_bytes ([0-9]+)$")
    message(FATAL_ERROR "${ELF} on ${MACHINE}: no decide_stack_bytes line\n${out}")
  endif()
  set(seen ${CMAKE_MATCH_1})
  if(seen GREATER bound)
    message(FATAL_ERROR "${ELF} on ${MACHINE}: decide() used ${seen} bytes of stack, more than the codegen report's "
      "bound of ${bound} bytes (${STACK_BOUND_REPORT}): the bound is wrong")
  endif()
  set(decide_stack "${decide_stack}, within the codegen bound of ${bound}")
endif()
message(STATUS "${MACHINE}: ${n_got} lines (${n_decisions} decisions and their command frames) bit-identical to the host build (${decide_stack})")
