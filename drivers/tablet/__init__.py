"""The tablet: a web page served by the robot, opened full-screen by the tablet's browser."""
