# Objects of the library's 'all' set (dexvip.sim.objects.object_set).
set: all
