# Copyright 2026 The tecpush_ros Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
:class:`LeanNode`: rclpy's ``Node`` whose topics carry no default QoS-event handlers.

rclpy gives every publisher and subscription two event handlers by default (incompatible
QoS, incompatible type), each a Python waitable that the executor walks at every wake-up of
the node.  On rclpy 7.1 a node with 20 publishers and 20 subscriptions, woken by ``/clock``
at 100 Hz, used 0.32 of a core with them and 0.11 without; the six nodes of the loop, idle
with the simulator at twice real time, 1.30 cores with them and 1.07 without (paused: 0.66
and 0.42).  The package's nodes wake at the simulator's clock rate times its real-time
factor, so they leave them out.  What is lost is one side's copy of a warning: a topic whose
two ends' QoS cannot match is still reported by the other end (``ros2 topic echo``, RViz,
any rclpy or rclcpp node keeps rclpy's defaults); between the package's own nodes an
incompatible pair would lose the messages the whole-loop tests count.  An
``event_callbacks`` given is used as it is.
"""

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node


class LeanNode(Node):
    """A ``Node`` whose publishers and subscriptions have no default QoS-event handlers."""

    def create_publisher(self, msg_type, topic, qos_profile, *, event_callbacks=None,
                         **kwargs):
        """Create a publisher as ``Node.create_publisher`` does, without default handlers."""
        if event_callbacks is None:
            event_callbacks = PublisherEventCallbacks(use_default_callbacks=False)
        return super().create_publisher(msg_type, topic, qos_profile,
                                        event_callbacks=event_callbacks, **kwargs)

    def create_subscription(self, msg_type, topic, callback, qos_profile, *,
                            event_callbacks=None, **kwargs):
        """Create a subscription as ``Node.create_subscription``, without default handlers."""
        if event_callbacks is None:
            event_callbacks = SubscriptionEventCallbacks(use_default_callbacks=False)
        return super().create_subscription(msg_type, topic, callback, qos_profile,
                                           event_callbacks=event_callbacks, **kwargs)
