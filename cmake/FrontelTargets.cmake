# frontel_target_defaults(<target>): the warning flags every frontel target uses.
function(frontel_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
endfunction()
