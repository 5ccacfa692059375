# Google Benchmark of the contact broad phase: hierarchical spatial hash against brute force
# (docs/contacts.md).
add_executable(contacts_bench contacts_bench.cc)
target_link_libraries(contacts_bench PRIVATE rod benchmark::benchmark warmstart_flags)
