# One folder per process: the algorithm library + a thin main (DESIGN.md §5).
add_subdirectory(bustool)
add_subdirectory(sim)
add_subdirectory(sensor)
add_subdirectory(tsdf)
add_subdirectory(map)
add_subdirectory(scorer)
add_subdirectory(executive)
add_subdirectory(eval)
