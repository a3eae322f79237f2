add_subdirectory(smamid)
add_subdirectory(smamid-watch)
