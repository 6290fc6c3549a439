# cmake -DQEMU=... -DMACHINE=mps2-an386 -DELF=x.elf -DEXPECTED=expected.txt -DMIN_DECISIONS=200 -P run_qemu_compare.cmake
# Runs an on-target test image under QEMU (semihosting) and requires its
# "command", "decision" and "firmware" lines (firmware_run.hpp) to equal,
# byte for byte and in order, the host build's for the same snapshots, and at
# least MIN_DECISIONS decisions.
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
string(REGEX MATCH "stack_bytes [0-9]+" stack "${out}")
message(STATUS "${MACHINE}: ${n_got} lines (${n_decisions} decisions and their command frames) bit-identical to the host build (${stack})")
