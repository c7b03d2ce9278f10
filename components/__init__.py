"""The component library: ports, fingers, soft tips, objects, the blind-grasp controller, assembly."""
if __name__ != "blindgrasp.components":
    raise ImportError("import this package as blindgrasp.components (install the project: make test), "
                      "not from the source folder: a second copy of its classes would not be "
                      "the installed ones")
from .controller import BlindGraspController
from .controller3d import BlindGraspController3D
from .errors import InitializationError, ModelError
from .finger import PlanarFinger
from .knowledge import GraspController
from .ports import Frame2D, Frame3D, JointSensorInput, JointSensorOutput, JointTorqueInput, JointTorqueOutput
from .rigid_object import RigidObject2D
from .rigid_object3d import RigidObject3D
from .rigid_tip import RigidTip
from .soft_tip import SoftTip
from .soft_tip3d import SoftTip3D
from .sources import ConstantTorque, FreeFrame, FreeFrame3D
from .spatial_finger import SpatialFinger
from .system import FlatSystem, System

COMPONENT_TYPES = {cls.type_name: cls for cls in (PlanarFinger, SoftTip, RigidTip, RigidObject2D, BlindGraspController,
                                                   ConstantTorque, FreeFrame)}
COMPONENT_TYPES.update({cls.type_name: cls for cls in (SpatialFinger, SoftTip3D, RigidObject3D,
                                                       BlindGraspController3D, FreeFrame3D)})   # 3-D (Sec. VI)

__all__ = ["BlindGraspController", "BlindGraspController3D", "ConstantTorque", "COMPONENT_TYPES", "FlatSystem",
           "FreeFrame", "FreeFrame3D", "Frame2D", "Frame3D", "GraspController", "InitializationError",
           "JointSensorInput", "JointSensorOutput", "JointTorqueInput", "JointTorqueOutput", "ModelError",
           "PlanarFinger", "RigidObject2D", "RigidObject3D", "RigidTip", "SoftTip", "SoftTip3D", "SpatialFinger",
           "System"]
