"""Helpers to read run folders back (imported by the study tests)."""

import xml.etree.ElementTree as ET


def last_frame(pvd):
    files = [d.get("file") for d in ET.parse(pvd).getroot().iter("DataSet")]
    return pvd.parent / files[-1]
