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

"""The goal and clock callbacks the nodes share: a goal set by parameters, a clock reset."""


def on_goal_parameters(node, forget):
    """
    Call ``forget()`` after a set of ``goal.*``: the latest of ``goal_pose`` and ``goal.*`` wins.

    The selector and the pusher keep the last ``goal_pose`` they received; a goal set later by
    parameters (as ``reorient`` does for each trial) replaces it.
    """
    def callback(params):
        if any(p.name.startswith('goal.') for p in params):
            forget()
    node.add_post_set_parameters_callback(callback)


def on_clock_back(node, forget, threshold=0.1):
    """
    Call ``forget()`` when ``node``'s clock jumps back by more than ``threshold`` [s].

    A simulator reset sends ``/clock`` back to zero: poses stamped before it would look
    fresh (a negative age) and buffers searched by time would mix the two runs.  The
    callback runs in the thread that takes ``/clock``; it must be quick and take the node's
    own locks.  rclpy's clock jump callbacks (``JumpThreshold``); the handle is kept on the
    node.
    """
    from rclpy.clock import JumpThreshold
    from rclpy.duration import Duration

    def jumped(jump):
        node.get_logger().info(f'the clock went back {-jump.delta.nanoseconds * 1e-9:.2f} s '
                               '(a simulator reset?): poses from before it are forgotten')
        forget()
    handle = node.get_clock().create_jump_callback(
        JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-int(threshold * 1e9)),
                      on_clock_change=False), post_callback=jumped)
    node.__dict__.setdefault('_clock_jump_handles', []).append(handle)
    return handle
