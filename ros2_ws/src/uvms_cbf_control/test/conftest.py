import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PKG = os.path.dirname(HERE)
SRC = os.path.dirname(PKG)
for p in (PKG, os.path.join(SRC, "uvms_model"), os.path.join(SRC, "uvms_scenario")):
    if p not in sys.path:
        sys.path.insert(0, p)
