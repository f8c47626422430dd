ep_test(test_eval test_box_iou.cpp test_detection_ap.cpp test_occupancy_miou.cpp test_grounding_metric.cpp
        test_trajectory_metrics.cpp)
