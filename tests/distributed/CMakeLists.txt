hhadp_test(NAME distributed_tests LABEL unit SOURCES test_lease_book.cpp
           LIBS hhadp::worker hhadp::trainer)
hhadp_test(NAME distributed_inproc_tests LABEL integration SOURCES test_inproc_training.cpp
           LIBS hhadp::worker hhadp::trainer TIMEOUT 600)
