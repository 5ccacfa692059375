# Google Benchmark of the contact broad phase: hierarchical spatial hash against brute force
# (docs/contacts.md).
if(NOT TARGET rod_contacts)
  message(STATUS "Skipping this benchmark: it needs rod_contacts, which is not built")
  return()
endif()
add_executable(contacts_bench contacts_bench.cc)
target_link_libraries(contacts_bench PRIVATE rod_contacts benchmark::benchmark warmstart_flags)
# Randomised fast rod-rod impacts: pass-through counts per time step and radius.
if(TARGET rod_solve)
  add_executable(impact_trials impact_trials.cc)
  target_link_libraries(impact_trials PRIVATE rod_contacts rod_solve warmstart_flags)
endif()
# The exact solvers on the same coupled contact systems of a scene (docs/contacts.md).
if(TARGET rod)
  add_executable(contact_factor_bench contact_factor_bench.cc)
  target_link_libraries(contact_factor_bench PRIVATE rod warmstart_flags)
endif()
