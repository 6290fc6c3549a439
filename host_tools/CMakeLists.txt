# host_tools/: the host side beside the board's runtime, bottom to top:
#   model/       dsarl_model: weights format, networks, world config (below codegen)
#   evaluation/  dsarl_evaluation: eval, tables, firmware in the loop, bus-log decoder, figures
#   trainer/     dsarl_trainer: the libtorch trainer
#   cli/         `dsarl` and the other programs (above codegen and all of these)
# cmake/library_graph.py prints the library graph and checks it has no cycle.
add_subdirectory(model)
add_subdirectory(evaluation)
if(Torch_FOUND)
  add_subdirectory(trainer)
endif()
add_subdirectory(cli)
