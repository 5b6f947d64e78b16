# Objects of the library's 'contactdb' set (dexvip.sim.objects.object_set).
set: contactdb
