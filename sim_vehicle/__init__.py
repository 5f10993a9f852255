"""sim_vehicle"""
