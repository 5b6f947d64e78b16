# Objects of the library's 'others' set (dexvip.sim.objects.object_set).
set: others
