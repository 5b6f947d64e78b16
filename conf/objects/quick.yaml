# Objects of the library's 'quick' set: the quickstart's three generated stand-ins (cup, door knob, light bulb),
# on which it learns within its budget (results/quickstart_learning.md).
set: quick
