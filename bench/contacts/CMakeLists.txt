# Google Benchmark of the contact broad phase: hierarchical spatial hash against brute force
# (docs/contacts.md).
if(NOT TARGET rod_contacts)
  message(STATUS "Skipping this benchmark: it needs rod_contacts, which is not built")
  return()
endif()
add_executable(contacts_bench contacts_bench.cc)
target_link_libraries(contacts_bench PRIVATE rod_contacts benchmark::benchmark warmstart_flags)
