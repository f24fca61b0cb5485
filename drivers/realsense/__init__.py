"""Intel RealSense D4xx through librealsense's Python wrapper (``pip install "mini-hw[realsense]"``)."""
