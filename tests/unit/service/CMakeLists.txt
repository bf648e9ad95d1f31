bo_add_test(test_service_status SOURCES test_svc_status.c LIBS bvhopt_service LABELS unit)
