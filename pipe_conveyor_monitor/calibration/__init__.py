"""The measured points a calibration fits: read from a CSV table or from a recording's
steady windows. Below the tools that fit them and the virtual rig that writes them.
"""
