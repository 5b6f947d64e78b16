# Objects of the library's 'quick' set (dexvip.sim.objects.object_set).
set: quick
