"""Any colour camera (a USB webcam, a video file) through OpenCV: ``driver = "uvc"``, colour only."""
