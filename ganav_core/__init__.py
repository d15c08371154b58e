"""GA-Nav core: pure Python (torch, numpy, OpenCV, scikit-image). Never imports ROS."""

__version__ = "0.1.0"
