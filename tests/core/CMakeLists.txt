ep_test(test_core test_status.cpp test_host_arena.cpp test_planner.cpp)
