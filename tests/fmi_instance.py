"""Test helper: an fmpy instance of either FMI version behind one small interface."""
from __future__ import annotations

from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from blindgrasp.cosim.fmi2_logger import callbacks


class FmiInstance:
    """fmpy slave of either version behind one small interface; records log messages."""

    def __init__(self, version: int, path: Path, unzipdir: Path, name: str = "inst"):
        self.v = version
        self.messages: list[str] = []
        md = read_model_description(str(path))
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = cls(guid=md.guid, unzipDirectory=str(unzipdir), modelIdentifier=md.coSimulation.modelIdentifier,
                       instanceName=name)
        if version == 2:          # this instance's own logger (fmpy's proxy is one per process)
            cb, self._keep = callbacks(lambda env, inst, status, cat, msg: self.messages.append(msg.decode()))
            self.fmu.instantiate(callbacks=cb)
        else:
            self.fmu.instantiate(logMessage=lambda env, status, cat, msg: self.messages.append(msg.decode()))

    def init(self, start=0.0):
        if self.v == 2:
            self.fmu.setupExperiment(startTime=start)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=start)

    def exit_init(self):
        self.fmu.exitInitializationMode()

    def get(self, vrs):
        return self.fmu.getReal(vrs) if self.v == 2 else self.fmu.getFloat64(vrs)

    def set(self, vrs, values):
        values = [float(x) for x in values]
        return self.fmu.setReal(vrs, values) if self.v == 2 else self.fmu.setFloat64(vrs, values)

    def step(self, t, h):
        return self.fmu.doStep(t, h)

    def close(self):
        self.fmu.freeInstance()
